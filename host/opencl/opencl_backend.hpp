// opencl_backend.hpp: the OpenCL implementation of the pipeline's stage interface.
#pragma once
#include <cstdint>
#include <memory>
#include <string>

#include "pipeline/stages.hpp"

namespace simfilter::ocl {
class Context;
}

namespace simfilter::pipeline {

/// Launch tunables of the OpenCL backend.
struct OpenCLTuning {
  int work_group = 64;          ///< work-items per group (clamped to the device's limit)
  std::uint64_t max_alloc = 0;  ///< largest buffer in bytes before a stage is split into
                                ///< batches; 0 = the device's CL_DEVICE_MAX_MEM_ALLOC_SIZE
};

/// True when an OpenCL platform with at least one device is installed. Never throws.
bool opencl_available();

/// Backend on the device `device` selects (see ocl::select_device). Throws ComputeError.
std::unique_ptr<StageBackend> make_opencl_backend(const std::string& device);

/// Backend on an existing context: its compiled programs are reused, so a caller that keeps the
/// context across runs compiles each kernel once.
std::unique_ptr<StageBackend> make_opencl_backend(std::shared_ptr<ocl::Context> context,
                                                  const OpenCLTuning& tuning = {});

}  // namespace simfilter::pipeline
