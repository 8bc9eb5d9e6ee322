// opencl_backend.hpp: the OpenCL implementation of the pipeline's stage interface.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/stages.hpp"

namespace simfilter {
class ComputeContext;
namespace ocl {
class Context;
}
}  // namespace simfilter

namespace simfilter::pipeline {

/// Launch tunables of the OpenCL backend.
struct OpenCLTuning {
  int work_group = 64;          ///< work-items per group (clamped to the device's limit)
  std::uint64_t max_alloc = 0;  ///< largest buffer in bytes before a stage is split into
                                ///< batches; 0 = the device's CL_DEVICE_MAX_MEM_ALLOC_SIZE
  bool tiles = true;  ///< ball sums of MCM, normals, frames and the bilateral step on tiles of up
                      ///< to 16 points of a cell per work-item (false: one point per work-item,
                      ///< the kernels' scalar forms; the same bits, tests/test_opencl_tiles.cpp)
};

/// One batch of output points [first, first + count) (whole cells, in sorted order). Every
/// neighbour-indexed buffer holds the batch's own points first, then the points of the other
/// cells its blocks reach (`extra`), packed; the kernels see a cell table whose starts point
/// into that packing (offset by first, which they subtract) and whose other cells are empty.
/// The single batch of a cloud that fits is the identity: first = 0, the original table.
struct StageBatch {
  std::uint32_t first = 0, count = 0, base = 0, span = 0;
  bool packed = false;
  std::vector<std::uint32_t> extra;              ///< cells packed after the batch's own
  std::vector<std::uint32_t> start, cell_count;  ///< remapped cell table (packed only)
};

/// Batches of whole cells such that no neighbour-indexed buffer exceeds max_alloc bytes
/// (window_elem bytes per point) and no output buffer does (out_elem bytes per point); the
/// neighbours are the points of the (2 hw + 1)^3 block of cells around each output cell. One
/// identity batch when everything fits. Throws ComputeError when one cell alone does not fit.
std::vector<StageBatch> plan_batches(const Octree& tree, int hw, std::size_t window_elem,
                                     std::size_t out_elem, std::uint64_t max_alloc);

/// True when an OpenCL platform with at least one device is installed. Never throws.
bool opencl_available();

/// Backend on the device `device` selects (see ocl::select_device). Throws ComputeError.
std::unique_ptr<StageBackend> make_opencl_backend(const std::string& device,
                                                  const OpenCLTuning& tuning = {});

/// Backend on the device of a public ComputeContext (its compiled programs are reused).
std::unique_ptr<StageBackend> make_opencl_backend(const ComputeContext& context,
                                                  const OpenCLTuning& tuning = {});

/// Backend on an existing context: its compiled programs are reused, so a caller that keeps the
/// context across runs compiles each kernel once.
std::unique_ptr<StageBackend> make_opencl_backend(std::shared_ptr<ocl::Context> context,
                                                  const OpenCLTuning& tuning = {});

}  // namespace simfilter::pipeline
