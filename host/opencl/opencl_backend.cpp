// opencl_backend.cpp: host side of the OpenCL stages: uploads the octree as plain arrays, splits
// the cloud into batches that fit the device's allocation limit, dispatches one work-item per
// point or per tile of a cell's points in sorted order, and collects event-profiled kernel times.
#include "opencl/opencl_backend.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "common/sf_morton.h"
#include "opencl/compute_context.hpp"
#include "opencl/context.hpp"

namespace simfilter::pipeline {

namespace {

using ocl::Buffer;
using ocl::Kernel;

// The octree's grid and cell table on the device (SF_TREE_ARGS of kernels/common/sf_block.h).
struct TreeBuffers {
  OctreeGrid grid;
  Buffer<cl_ulong> keys;
  Buffer<cl_uint> start, count;
  cl_uint cells = 0;
  Buffer<cl_uint> nbr;  // 27 neighbour cell indices per cell (cell_nbr of sf_block.h)
  Buffer<cl_uint> dir;  // first cell of each coarse cell (cell_dir of sf_block.h)
  cl_uint dir_shift = 0, dir_cells = 0;
};

// Sets kernel arguments in order; the tree expands to its thirteen SF_TREE_ARGS.
class Args {
 public:
  explicit Args(Kernel& k) : k_(k) {}
  template <class T>
  Args& operator<<(const T& v) {
    k_.arg(i_++, v);
    return *this;
  }
  Args& operator<<(const TreeBuffers& t) {
    *this << t.grid.min[0] << t.grid.min[1] << t.grid.min[2] << t.grid.inv_cell
          << static_cast<cl_uint>(t.grid.dim) << t.keys << t.start << t.count << t.cells << t.nbr
          << t.dir << t.dir_shift << t.dir_cells;
    return *this;
  }

 private:
  Kernel& k_;
  cl_uint i_ = 0;
};

using Batch = StageBatch;

// The tiles of the similarity kernel for a batch: runs of at most `tile` consecutive points whose
// cells lie in a box of at most 2 cells per axis (so the union of their candidate blocks is at
// most one cell wider per axis than one block), as (batch index of the first point, count,
// cell-table index of the first point's cell). Greedy over the batch's cells in table order: a
// cell tops up the open tile when its cell fits the box, its remaining points fill whole tiles,
// and its last ones open the next tile.
std::vector<cl_uint> similarity_tiles(const Octree& tree, const Batch& bt, std::uint32_t tile) {
  const auto& start = tree.cell_start();
  const auto& count = tree.cell_count();
  const auto& keys = tree.cell_keys();
  std::vector<cl_uint> tiles;
  tiles.reserve(3 * (bt.count / tile + 1) * 2);
  std::uint32_t open = 0;  // points in the open tile (its entry is the last one)
  sf_uint lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  auto c = static_cast<std::size_t>(std::lower_bound(start.begin(), start.end(), bt.first) -
                                    start.begin());
  for (; c < start.size() && start[c] < bt.first + bt.count; ++c) {
    const sf_uint x[3] = {sf_morton_decode_x(keys[c]), sf_morton_decode_y(keys[c]),
                          sf_morton_decode_z(keys[c])};
    std::uint32_t at = start[c] - bt.first, left = count[c];
    if (open > 0) {
      bool fits = true;
      for (int a = 0; a < 3; ++a) fits = fits && std::max(hi[a], x[a]) - std::min(lo[a], x[a]) < 2;
      if (fits) {
        for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], x[a]), hi[a] = std::max(hi[a], x[a]);
        const std::uint32_t take = std::min(left, tile - open);
        open += take;
        tiles[tiles.size() - 2] = open;
        at += take;
        left -= take;
        if (open == tile) open = 0;
      } else {
        open = 0;
      }
    }
    while (left > 0) {
      const std::uint32_t take = std::min(left, tile);
      tiles.push_back(at);
      tiles.push_back(take);
      tiles.push_back(static_cast<cl_uint>(c));
      if (take < tile) {  // the cell's last points: the open tile
        open = take;
        for (int a = 0; a < 3; ++a) lo[a] = hi[a] = x[a];
      }
      at += take;
      left -= take;
    }
  }
  return tiles;
}

class OpenCLBackend final : public StageBackend {
 public:
  OpenCLBackend(std::shared_ptr<ocl::Context> ctx, const OpenCLTuning& tuning)
      : ctx_(std::move(ctx)), tuning_(tuning) {
    const std::size_t dev_max = std::max<std::size_t>(1, ctx_->device().max_work_group);
    local_ =
        std::min<std::size_t>(static_cast<std::size_t>(std::max(1, tuning.work_group)), dev_max);
    max_alloc_ = tuning.max_alloc ? tuning.max_alloc : ctx_->device().max_alloc;
    // A CPU device reads host memory directly: read-only inputs alias the host arrays instead
    // of being copied (less memory, no copy time).
    if (ctx_->device().type == "cpu") read_only_ |= CL_MEM_USE_HOST_PTR;
  }

  std::string name() const override { return "opencl"; }
  std::string device() const override { return ctx_->device().name; }
  double take_device_seconds() override { return std::exchange(device_seconds_, 0.0); }
  double take_compile_seconds() override { return std::exchange(compile_seconds_, 0.0); }

  void mcm_step(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    if (n == 0) return;
    const TreeBuffers t = ball_tree(tree, p.radius);
    const int hw = tree.halfwidth_for(p.radius);
    const auto &X = tree.sorted_x(), &Y = tree.sorted_y(), &Z = tree.sorted_z();
    std::vector<float> weights;
    if (p.mcm_inverse_density) {
      weights.resize(n);
      for (const Batch& bt : plan(tree, hw, sizeof(float), sizeof(float))) {
        const TreeBuffers tb = tree_for(t, bt);
        auto x = window(tree, X, bt), y = window(tree, Y, bt), z = window(tree, Z, bt);
        auto w = ctx_->buffer<float>(bt.count, CL_MEM_WRITE_ONLY);
        Kernel k = kernel(p, "ball_weights");
        Args(k) << bt.first << bt.count << bt.base << x << y << z << tb << p.radius << w;
        launch(k, bt.count);
        fetch(w, weights.data() + bt.first, bt.count);
      }
    }
    const cl_int weighted = p.mcm_inverse_density ? 1 : 0;
    const float inv_shell = sf_taper_inv_shell(p.radius, p.mcm_taper);
    // Outputs per point: the nine moments (the largest), then positions and flags.
    for (const Batch& bt : plan(tree, hw, sizeof(float), 9 * sizeof(float))) {
      const TreeBuffers tb = tree_for(t, bt);
      auto x = window(tree, X, bt), y = window(tree, Y, bt), z = window(tree, Z, bt);
      auto w = weighted ? window(tree, weights, bt) : ctx_->buffer<float>(1);
      auto sx = out<float>(bt), sy = out<float>(bt), sz = out<float>(bt);
      auto fl = batch_in(b.flags, bt, CL_MEM_READ_WRITE);
      // Two kernels: the ball sums (data-dependent loops, one point per work-item), then the
      // eigen solve and projection, 16 points per work-item on float16 lanes.
      auto mom = ctx_->buffer<float>(static_cast<std::size_t>(bt.count) * 9, CL_MEM_READ_WRITE);
      auto iso = ctx_->buffer<cl_uchar>(bt.count, CL_MEM_READ_WRITE);
      if (tuning_.tiles && !weighted && !(inv_shell > 0.0f)) {
        // The default step: tiles of up to 16 points of one cell, one per work-item, their
        // ball sums on vector lanes over the shared candidates (same bits as mcm_moments).
        const Tiles tiles = upload_tiles(cell_tiles(tree, bt, kMcmTile));
        Kernel k = kernel(p, "mcm_moments_tiles");
        Args(k) << bt.count << tiles.count << tiles.buf << static_cast<cl_uint>(bt.first - bt.base)
                << bt.base << x << y << z << tb << p.radius << mom << iso << fl;
        launch(k, tiles.count);
      } else {
        Kernel k = kernel(p, "mcm_moments");
        Args(k) << bt.first << bt.count << bt.base << x << y << z << tb << p.radius << weighted << w
                << inv_shell << mom << iso << fl;
        launch(k, bt.count);
      }
      Kernel kp = kernel(p, "mcm_project");
      Args(kp) << bt.count << static_cast<cl_uint>(bt.first - bt.base) << x << y << z << mom << iso
               << sx << sy << sz;
      launch(kp, (bt.count + 15) / 16);  // 16 points per work-item
      fetch(sx, b.sx.data() + bt.first, bt.count);
      fetch(sy, b.sy.data() + bt.first, bt.count);
      fetch(sz, b.sz.data() + bt.first, bt.count);
      fetch(fl, b.flags.data() + bt.first, bt.count);
    }
  }

  void normals(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    if (n == 0) return;
    const TreeBuffers t = ball_tree(tree, p.radius);
    const int hw = tree.halfwidth_for(p.radius);
    const cl_int mode = p.orientation == NormalOrientation::TowardsViewpoint ? 1
                        : p.orientation == NormalOrientation::InputNormals   ? 2
                                                                             : 0;
    const bool input = mode == 2;
    if (input && (b.inx.size() < n || b.iny.size() < n || b.inz.size() < n))
      throw ComputeError("normals: input-normal orientation without input normals");
    // Outputs per point: six covariance entries (padded to 16 points), then the normal.
    for (const Batch& bt : plan(tree, hw, sizeof(float), 7 * sizeof(float))) {
      const TreeBuffers tb = tree_for(t, bt);
      auto x = window(tree, tree.sorted_x(), bt), y = window(tree, tree.sorted_y(), bt),
           z = window(tree, tree.sorted_z(), bt);
      auto inx = input ? batch_in(b.inx, bt) : ctx_->buffer<float>(1);
      auto iny = input ? batch_in(b.iny, bt) : ctx_->buffer<float>(1);
      auto inz = input ? batch_in(b.inz, bt) : ctx_->buffer<float>(1);
      auto nx = out<float>(bt), ny = out<float>(bt), nz = out<float>(bt);
      auto fl = batch_in(b.flags, bt, CL_MEM_READ_WRITE);
      // Two kernels, as MCM: the ball covariances, then 16 eigen solves per work-item.
      const cl_uint stride = (bt.count + 15u) / 16u * 16u;
      auto mom = ctx_->buffer<float>(static_cast<std::size_t>(stride) * 6, CL_MEM_READ_WRITE);
      auto ok = ctx_->buffer<cl_uchar>(stride, CL_MEM_READ_WRITE);
      if (tuning_.tiles) {
        // Tiles of up to 16 points of one cell per work-item, as the MCM step's.
        const Tiles tiles = upload_tiles(cell_tiles(tree, bt, kMcmTile));
        Kernel k = kernel(p, "normals_moments_tiles");
        Args(k) << bt.count << stride << tiles.count << tiles.buf
                << static_cast<cl_uint>(bt.first - bt.base) << bt.base << x << y << z << tb
                << p.radius << mom << ok << fl;
        launch(k, tiles.count);
      } else {
        Kernel k = kernel(p, "normals_moments");
        Args(k) << bt.first << bt.count << stride << bt.base << x << y << z << tb << p.radius << mom
                << ok << fl;
        launch(k, stride);
      }
      Kernel kf = kernel(p, "normals_finish");
      Args(kf) << bt.count << stride << static_cast<cl_uint>(bt.first - bt.base) << x << y << z
               << mode << p.orient_point[0] << p.orient_point[1] << p.orient_point[2] << inx << iny
               << inz << mom << ok << nx << ny << nz;
      launch(kf, stride / 16u);
      fetch(nx, b.nx.data() + bt.first, bt.count);
      fetch(ny, b.ny.data() + bt.first, bt.count);
      fetch(nz, b.nz.data() + bt.first, bt.count);
      fetch(fl, b.flags.data() + bt.first, bt.count);
    }
  }

  void frames(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    if (n == 0) return;
    const TreeBuffers t = ball_tree(tree, p.radius);
    const int hw = tree.halfwidth_for(p.radius);
    // Flags are read for neighbours and written for the batch: keep the input intact.
    const std::vector<std::uint8_t> flags_in = b.flags;
    // Outputs per point: six covariance entries (padded to 16 points), then t1 and flags.
    for (const Batch& bt : plan(tree, hw, sizeof(float), 7 * sizeof(float))) {
      const TreeBuffers tb = tree_for(t, bt);
      auto x = window(tree, tree.sorted_x(), bt), y = window(tree, tree.sorted_y(), bt),
           z = window(tree, tree.sorted_z(), bt);
      auto nx = window(tree, b.nx, bt), ny = window(tree, b.ny, bt), nz = window(tree, b.nz, bt);
      auto fin = window(tree, flags_in, bt);
      auto tx = out<float>(bt), ty = out<float>(bt), tz = out<float>(bt);
      auto fout = out<std::uint8_t>(bt);
      const cl_uint stride = (bt.count + 15u) / 16u * 16u;
      auto mom = ctx_->buffer<float>(static_cast<std::size_t>(stride) * 6, CL_MEM_READ_WRITE);
      if (tuning_.tiles) {
        const Tiles tiles = upload_tiles(cell_tiles(tree, bt, kMcmTile));
        Kernel k = kernel(p, "frames_moments_tiles");
        Args(k) << bt.count << stride << tiles.count << tiles.buf
                << static_cast<cl_uint>(bt.first - bt.base) << bt.base << x << y << z << tb
                << p.radius << nx << ny << nz << fin << mom;
        launch(k, tiles.count);
      } else {
        Kernel k = kernel(p, "frames_moments");
        Args(k) << bt.first << bt.count << stride << bt.base << x << y << z << tb << p.radius << nx
                << ny << nz << fin << mom;
        launch(k, stride);
      }
      Kernel kf = kernel(p, "frames_finish");
      Args(kf) << bt.count << stride << static_cast<cl_uint>(bt.first - bt.base) << p.frame_gap
               << nx << ny << nz << fin << mom << tx << ty << tz << fout;
      launch(kf, stride / 16u);
      fetch(tx, b.t1x.data() + bt.first, bt.count);
      fetch(ty, b.t1y.data() + bt.first, bt.count);
      fetch(tz, b.t1z.data() + bt.first, bt.count);
      fetch(fout, b.flags.data() + bt.first, bt.count);
    }
  }

  void descriptors(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    if (n == 0) return;
    if (p.grid < 2 || p.grid > kMaxGrid) throw ComputeError("descriptors: grid out of range");
    const TreeBuffers t = ball_tree(tree, p.radius);
    const int hw = tree.halfwidth_for(p.radius);
    const float r = p.radius;
    // The reference's constants, computed the same way.
    const float spacing = 2.0f * r / static_cast<float>(p.grid);
    const float width = p.rbf_width * spacing;
    const float inv2s2 = 1.0f / (2.0f * width * width);
    const cl_int value = p.descriptor_value == DescriptorValue::HeightOfV ? 0 : 1;
    const cl_int samples = std::min(p.rbf_samples, kMaxRbfSamples);
    const std::size_t gg = static_cast<std::size_t>(p.grid) * static_cast<std::size_t>(p.grid);
    b.desc.resize(n * gg);
    for (const Batch& bt : plan(tree, hw, sizeof(float), gg * sizeof(float))) {
      const TreeBuffers tb = tree_for(t, bt);
      auto x = window(tree, tree.sorted_x(), bt), y = window(tree, tree.sorted_y(), bt),
           z = window(tree, tree.sorted_z(), bt);
      auto vx = window(tree, b.vx, bt), vy = window(tree, b.vy, bt), vz = window(tree, b.vz, bt);
      const bool graph = value == 1;
      auto px = graph ? window(tree, b.px, bt) : ctx_->buffer<float>(1);
      auto py = graph ? window(tree, b.py, bt) : ctx_->buffer<float>(1);
      auto pz = graph ? window(tree, b.pz, bt) : ctx_->buffer<float>(1);
      auto nx = window(tree, b.nx, bt), ny = window(tree, b.ny, bt), nz = window(tree, b.nz, bt);
      auto tix = window(tree, b.t1x, bt), tiy = window(tree, b.t1y, bt),
           tiz = window(tree, b.t1z, bt);
      auto fl = window(tree, b.flags, bt);
      auto desc = out_to(b.desc, bt, gg);
      auto tx = out<float>(bt), ty = out<float>(bt), tz = out<float>(bt);
      Kernel k = kernel(p, "descriptors");
      Args(k) << bt.first << bt.count << bt.base << x << y << z << tb << r << spacing << inv2s2
              << value << samples << p.rbf_ridge << vx << vy << vz << px << py << pz << nx << ny
              << nz << tix << tiy << tiz << fl << desc << tx << ty << tz;
      launch(k, bt.count);
      fetch(desc, b.desc.data() + static_cast<std::size_t>(bt.first) * gg, bt.count * gg);
      fetch(tx, b.t1x.data() + bt.first, bt.count);
      fetch(ty, b.t1y.data() + bt.first, bt.count);
      fetch(tz, b.t1z.data() + bt.first, bt.count);
    }
  }

  void similarity(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    if (n == 0) return;
    const TreeBuffers t = upload_tree(tree);
    const std::size_t gg = static_cast<std::size_t>(p.grid) * static_cast<std::size_t>(p.grid);
    if (b.desc.size() < n * gg) throw ComputeError("similarity: descriptors missing");
    const float inv_s2 = 1.0f / (p.sigma * p.sigma);
    const cl_int search = p.search;
    for (const Batch& bt : plan(tree, search, gg * sizeof(float), sizeof(float))) {
      const TreeBuffers tb = tree_for(t, bt);
      auto sx = window(tree, tree.sorted_x(), bt), sy = window(tree, tree.sorted_y(), bt),
           sz = window(tree, tree.sorted_z(), bt);
      auto vx = window(tree, b.vx, bt), vy = window(tree, b.vy, bt), vz = window(tree, b.vz, bt);
      auto nx = window(tree, b.nx, bt), ny = window(tree, b.ny, bt), nz = window(tree, b.nz, bt);
      auto tx = window(tree, b.t1x, bt), ty = window(tree, b.t1y, bt), tz = window(tree, b.t1z, bt);
      auto px = window(tree, b.px, bt), py = window(tree, b.py, bt), pz = window(tree, b.pz, bt);
      auto fl = window(tree, b.flags, bt);
      auto desc = window(tree, b.desc, bt, gg);
      // Heights in each point's own frame, once per window point.
      auto hx = ctx_->buffer<float>(bt.span), hy = ctx_->buffer<float>(bt.span),
           hz = ctx_->buffer<float>(bt.span);
      Kernel kh = kernel(p, "local_heights");
      Args(kh) << bt.span << vx << vy << vz << nx << ny << nz << tx << ty << tz << hx << hy << hz;
      launch(kh, bt.span);
      auto ox = out_to(b.ox, bt), oy = out_to(b.oy, bt), oz = out_to(b.oz, bt),
           ws = out_to(b.wsum, bt);
      auto nc = out_to(b.ncand, bt);
      // One work-item per tile of up to kSimilarityTile points (shared candidates).
      const Tiles tiles = upload_tiles(similarity_tiles(tree, bt, kSimilarityTile));
      Kernel k = kernel(p, "similarity");
      Args(k) << tiles.count << tiles.buf << static_cast<cl_uint>(bt.first - bt.base) << bt.base
              << sx << sy << sz << tb << search << inv_s2 << desc << hx << hy << hz << fl << px
              << py << pz << nx << ny << nz << tx << ty << tz << ox << oy << oz << ws << nc;
      launch(k, tiles.count);
      fetch(ox, b.ox.data() + bt.first, bt.count);
      fetch(oy, b.oy.data() + bt.first, bt.count);
      fetch(oz, b.oz.data() + bt.first, bt.count);
      fetch(ws, b.wsum.data() + bt.first, bt.count);
      fetch(nc, b.ncand.data() + bt.first, bt.count);
    }
  }

  void bilateral_step(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    if (n == 0) return;
    const TreeBuffers t = ball_tree(tree, p.radius);
    const int hw = tree.halfwidth_for(p.radius);
    const float inv2d = 1.0f / (2.0f * p.sigma_d * p.sigma_d);
    const float inv2n = 1.0f / (2.0f * p.sigma_n * p.sigma_n);
    if (p.sides && (b.inx.size() < n || b.iny.size() < n || b.inz.size() < n))
      throw ComputeError("bilateral: separate sides without input normals");
    const cl_int sides = p.sides ? 1 : 0;
    for (const Batch& bt : plan(tree, hw, sizeof(float), sizeof(float))) {
      const TreeBuffers tb = tree_for(t, bt);
      auto x = window(tree, tree.sorted_x(), bt), y = window(tree, tree.sorted_y(), bt),
           z = window(tree, tree.sorted_z(), bt);
      auto inx = p.sides ? window(tree, b.inx, bt) : ctx_->buffer<float>(1);
      auto iny = p.sides ? window(tree, b.iny, bt) : ctx_->buffer<float>(1);
      auto inz = p.sides ? window(tree, b.inz, bt) : ctx_->buffer<float>(1);
      auto ox = out<float>(bt), oy = out<float>(bt), oz = out<float>(bt);
      auto fl = batch_in(b.flags, bt, CL_MEM_READ_WRITE);
      if (tuning_.tiles) {
        // Tiles of up to 16 points of one cell per work-item, as the MCM step's.
        const Tiles tiles = upload_tiles(cell_tiles(tree, bt, kMcmTile));
        Kernel k = kernel(p, "bilateral_step_tiles");
        Args(k) << tiles.count << tiles.buf << static_cast<cl_uint>(bt.first - bt.base) << bt.base
                << x << y << z << tb << p.radius << inv2d << inv2n << sides << inx << iny << inz
                << ox << oy << oz << fl;
        launch(k, tiles.count);
      } else {
        Kernel k = kernel(p, "bilateral_step");
        Args(k) << bt.first << bt.count << bt.base << x << y << z << tb << p.radius << inv2d
                << inv2n << sides << inx << iny << inz << ox << oy << oz << fl;
        launch(k, bt.count);
      }
      fetch(ox, b.ox.data() + bt.first, bt.count);
      fetch(oy, b.oy.data() + bt.first, bt.count);
      fetch(oz, b.oz.data() + bt.first, bt.count);
      fetch(fl, b.flags.data() + bt.first, bt.count);
    }
  }

 private:
  // Every kernel file in one program: a driver pays a fixed cost per program build (PoCL about
  // 0.07 s with its cache warm, most of a small cloud's run over six files), so a run pays it
  // once. Its options are every stage's: the work-group size; correctly rounded / and sqrt, so
  // that the device rounds as the host does (no -cl-fast-relaxed-math); the descriptor and
  // similarity stages' constants, which are the run's parameters.
  Kernel kernel(const StageParams& p, const char* name) {
    static const std::vector<std::string> files = {
        "mcm.cl", "normals.cl", "frames.cl", "descriptors.cl", "similarity.cl", "bilateral.cl"};
    std::string opts =
        "-cl-fp32-correctly-rounded-divide-sqrt -DWG_SIZE=" + std::to_string(local_) +
        " -DGRID=" + std::to_string(p.grid) +
        " -DRBF_SOLVE=" + (p.interpolation == Interpolation::RbfSolve ? "1" : "0") +
        " -DMAX_RBF_SAMPLES=" + std::to_string(kMaxRbfSamples) +
        " -DSF_SIM_TILE=" + std::to_string(kSimilarityTile);
    if (p.self_weight > 0.f) {
      // Exact: a hexadecimal float literal (the kernel multiplies it as a float, as the host).
      char lit[48];
      std::snprintf(lit, sizeof lit, "%af", static_cast<double>(p.self_weight));
      opts += std::string(" -DSF_SELF_WEIGHT=") + lit;
    }
    // Counted as compiling when the call built a program (a cache hit costs microseconds).
    const int builds = ctx_->builds();
    const auto t0 = std::chrono::steady_clock::now();
    Kernel k = ctx_->kernel(files, opts, name);
    if (ctx_->builds() != builds)
      compile_seconds_ +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return k;
  }

  void launch(const Kernel& k, std::size_t count) {
    if (!ctx_->first_launch(k)) {
      device_seconds_ += ctx_->run(k, count, local_);
      return;
    }
    // A driver may finish compiling a kernel at its first launch (PoCL builds its work-group
    // function then: about a second per kernel when its cache is empty): what that launch took
    // beyond its kernel time counts as compiling.
    const auto t0 = std::chrono::steady_clock::now();
    const double dev = ctx_->run(k, count, local_);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    device_seconds_ += dev;
    compile_seconds_ += std::max(0.0, wall - dev);
  }

  // The tiles of a batch for the tiled kernels: each of its cells split into runs of at most
  // `tile` consecutive points, as (batch index of the first point, count, cell index).
  static std::vector<cl_uint> cell_tiles(const Octree& tree, const Batch& bt, std::uint32_t tile) {
    const auto& start = tree.cell_start();
    const auto& count = tree.cell_count();
    std::vector<cl_uint> tiles;
    tiles.reserve(3 * (bt.count / tile + 1) * 2);
    auto c = static_cast<std::size_t>(std::lower_bound(start.begin(), start.end(), bt.first) -
                                      start.begin());
    for (; c < start.size() && start[c] < bt.first + bt.count; ++c)
      for (std::uint32_t j = 0; j < count[c]; j += tile) {
        tiles.push_back(start[c] - bt.first + j);
        tiles.push_back(std::min(tile, count[c] - j));
        tiles.push_back(static_cast<cl_uint>(c));
      }
    return tiles;
  }
  // A tile list on the device and its tile count (three entries per tile).
  struct Tiles {
    Buffer<cl_uint> buf;
    cl_uint count;
  };
  Tiles upload_tiles(const std::vector<cl_uint>& tl) const {
    return {ctx_->upload(tl), static_cast<cl_uint>(tl.size() / 3)};
  }
  // Points per tile of the ball sums of MCM, normals and frames (SF_TILE of
  // kernels/common/sf_block.h: the lanes of a float16).
  static constexpr std::uint32_t kMcmTile = 16;
  // Points per similarity tile (SF_SIM_TILE of kernels/similarity.cl: 8 or 16; 16 measured
  // faster, bench/throughput/RESULTS.md run 5).
  static constexpr std::uint32_t kSimilarityTile = 16;

  // The tree of a ball stage: the kernels keep the slot ranges of at most 3 cells per axis
  // (sf_ball_cells), which the octree's level choice (cell edge > r with a margin) guarantees.
  TreeBuffers ball_tree(const Octree& tree, float r) const {
    const float rr = std::fabs(r) * (1.0f + 0x1p-20f);
    if (tree.grid().dim > 1 && !(rr < tree.grid().cell))
      throw ComputeError("OpenCL: the ball radius exceeds the octree's cell edge");
    return upload_tree(tree);
  }

  TreeBuffers upload_tree(const Octree& tree) const {
    TreeBuffers t;
    t.grid = tree.grid();
    t.cells = static_cast<cl_uint>(tree.num_cells());
    if (tree.num_cells() * sizeof(cl_ulong) > max_alloc_)
      throw ComputeError("OpenCL: the octree's cell table exceeds the device's largest buffer");
    t.keys = ctx_->upload(tree.cell_keys());
    t.start = ctx_->upload(tree.cell_start());
    t.count = ctx_->upload(tree.cell_count());
    t.nbr = ctx_->upload(neighbour_cells(tree));
    std::vector<cl_uint> dir;
    coarse_directory(tree, dir, t.dir_shift);
    t.dir_cells = static_cast<cl_uint>(dir.size() - 1);
    t.dir = ctx_->upload(dir);
    return t;
  }

  // The kernels' cell directory: the deepest coarser level with at most about two entries per
  // non-empty cell (as the host octree's own), and for each of its cells the index of the first
  // cell-table entry at or after it, plus the table's end.
  static void coarse_directory(const Octree& tree, std::vector<cl_uint>& dir, cl_uint& shift) {
    const auto& keys = tree.cell_keys();
    const int level = tree.grid().level;
    int coarse = level;
    while (coarse > 0 && (std::size_t{1} << (3 * coarse)) > 2 * keys.size() + 64) --coarse;
    shift = static_cast<cl_uint>(3 * (level - coarse));
    const std::size_t n = std::size_t{1} << (3 * coarse);
    dir.resize(n + 1);
    std::size_t ci = 0;
    for (std::size_t c = 0; c <= n; ++c) {
      while (ci < keys.size() && (keys[ci] >> shift) < c) ++ci;
      dir[c] = static_cast<cl_uint>(ci);
    }
  }

  // For each cell, the cell-table index of the 27 cells around it (dz, dy, dx in -1..1, x
  // fastest), Octree::kNone where empty or outside the grid: one exact lookup per entry here
  // saves the kernels a search per cell and per point.
  static std::vector<cl_uint> neighbour_cells(const Octree& tree) {
    const auto& keys = tree.cell_keys();
    const long long top = static_cast<long long>(tree.grid().dim) - 1;
    std::vector<cl_uint> nbr(keys.size() * 27, Octree::kNone);
    for (std::size_t c = 0; c < keys.size(); ++c) {
      const long long cx = sf_morton_decode_x(keys[c]), cy = sf_morton_decode_y(keys[c]),
                      cz = sf_morton_decode_z(keys[c]);
      cl_uint* out = nbr.data() + c * 27;
      for (long long dz = -1; dz <= 1; ++dz)
        for (long long dy = -1; dy <= 1; ++dy)
          for (long long dx = -1; dx <= 1; ++dx, ++out) {
            const long long x = cx + dx, y = cy + dy, z = cz + dz;
            if (x < 0 || y < 0 || z < 0 || x > top || y > top || z > top) continue;
            *out = tree.find_cell(sf_morton_encode(static_cast<sf_uint>(x), static_cast<sf_uint>(y),
                                                   static_cast<sf_uint>(z)));
          }
    }
    return nbr;
  }

  // Neighbour-indexed input (width values per point): the whole of v for the identity batch,
  // else the batch's own points then its extra cells, packed.
  template <class T>
  Buffer<T> window(const Octree& tree, const std::vector<T>& v, const Batch& bt,
                   std::size_t width = 1) const {
    if (v.size() < tree.num_points() * width)
      throw ComputeError("OpenCL backend: an input buffer is shorter than the cloud");
    if (!bt.packed) return ctx_->buffer<T>(v.size(), read_only_, v.data());
    std::vector<T> packed(static_cast<std::size_t>(bt.span) * width);
    auto at = std::copy(v.begin() + static_cast<std::ptrdiff_t>(bt.first * width),
                        v.begin() + static_cast<std::ptrdiff_t>((bt.first + bt.count) * width),
                        packed.begin());
    for (std::uint32_t c : bt.extra) {
      const std::size_t s0 = tree.cell_start()[c], s1 = s0 + tree.cell_count()[c];
      at = std::copy(v.begin() + static_cast<std::ptrdiff_t>(s0 * width),
                     v.begin() + static_cast<std::ptrdiff_t>(s1 * width), at);
    }
    return ctx_->buffer<T>(packed.size(), CL_MEM_READ_ONLY, packed.data());
  }
  // The cell table a batch's kernels see.
  TreeBuffers tree_for(const TreeBuffers& whole, const Batch& bt) const {
    if (!bt.packed) return whole;
    TreeBuffers t = whole;
    t.start = ctx_->upload(bt.start);
    t.count = ctx_->upload(bt.cell_count);
    return t;
  }
  // Batch-indexed input (or input/output): elements [first, first + count) of v.
  template <class T>
  Buffer<T> batch_in(const std::vector<T>& v, const Batch& bt,
                     cl_mem_flags flags = CL_MEM_READ_ONLY) const {
    if (v.size() < static_cast<std::size_t>(bt.first) + bt.count)
      throw ComputeError("OpenCL backend: an input buffer is shorter than the cloud");
    return ctx_->buffer<T>(bt.count, flags == CL_MEM_READ_ONLY ? read_only_ : flags,
                           v.data() + bt.first);
  }
  template <class T>
  Buffer<T> out(const Batch& bt) const {
    return ctx_->buffer<T>(bt.count, CL_MEM_WRITE_ONLY);
  }
  // Output written straight into elements [first, first + count) of dst (width values per
  // point) on a CPU device (no device copy beside the host array; fetch() then reads it onto
  // itself, which OpenCL defines once the kernel has finished), else a device buffer. dst must
  // not be read by the same kernel.
  template <class T>
  Buffer<T> out_to(std::vector<T>& dst, const Batch& bt, std::size_t width = 1) const {
    const std::size_t count = static_cast<std::size_t>(bt.count) * width;
    if (dst.size() < static_cast<std::size_t>(bt.first) * width + count)
      throw ComputeError("OpenCL backend: an output buffer is shorter than the cloud");
    if (!(read_only_ & CL_MEM_USE_HOST_PTR)) return ctx_->buffer<T>(count, CL_MEM_WRITE_ONLY);
    return ctx_->buffer<T>(count, CL_MEM_WRITE_ONLY | CL_MEM_USE_HOST_PTR,
                           dst.data() + static_cast<std::size_t>(bt.first) * width);
  }
  template <class T>
  void fetch(const Buffer<T>& buf, T* dst, std::size_t count) const {
    if (count) ocl::read_buffer(ctx_->queue(), buf.get(), 0, count * sizeof(T), dst);
  }

  std::vector<Batch> plan(const Octree& tree, int hw, std::size_t window_elem,
                          std::size_t out_elem) const {
    return plan_batches(tree, hw, window_elem, out_elem, max_alloc_);
  }

  std::shared_ptr<ocl::Context> ctx_;
  OpenCLTuning tuning_;
  std::size_t local_ = 64;
  std::uint64_t max_alloc_ = 0;
  cl_mem_flags read_only_ = CL_MEM_READ_ONLY;  // read-only inputs (+ USE_HOST_PTR on a CPU)
  double device_seconds_ = 0.0;
  double compile_seconds_ = 0.0;
};

}  // namespace

std::vector<StageBatch> plan_batches(const Octree& tree, int hw, std::size_t window_elem,
                                     std::size_t out_elem, std::uint64_t max_alloc) {
  using Batch = StageBatch;
  const std::size_t n = tree.num_points();
  const std::uint64_t cap_window = max_alloc / window_elem;
  const std::uint64_t cap_out = max_alloc / out_elem;
  if (n <= cap_window && n <= cap_out) {
    Batch all;
    all.count = all.span = static_cast<std::uint32_t>(n);
    return {all};
  }
  const auto& keys = tree.cell_keys();
  const auto& start = tree.cell_start();
  const auto& count = tree.cell_count();
  const std::size_t cells = keys.size();
  const long long top = static_cast<long long>(tree.grid().dim) - 1;
  // mark[c] = 2 * batch + 1 when cell c is in the batch, 2 * batch + 2 when it is an extra.
  std::vector<std::uint32_t> mark(cells, 0);
  std::vector<std::uint32_t> block;
  std::vector<Batch> out;
  std::uint32_t id = 0;
  std::uint64_t own = 0, extra = 0;
  Batch cur;
  auto block_of = [&](std::size_t c) {
    block.clear();
    const long long cx = sf_morton_decode_x(keys[c]), cy = sf_morton_decode_y(keys[c]),
                    cz = sf_morton_decode_z(keys[c]);
    for (long long z = std::max(0LL, cz - hw); z <= std::min(top, cz + hw); ++z)
      for (long long y = std::max(0LL, cy - hw); y <= std::min(top, cy + hw); ++y)
        for (long long x = std::max(0LL, cx - hw); x <= std::min(top, cx + hw); ++x) {
          const std::uint32_t ci = tree.find_cell(sf_morton_encode(
              static_cast<sf_uint>(x), static_cast<sf_uint>(y), static_cast<sf_uint>(z)));
          if (ci != Octree::kNone) block.push_back(ci);
        }
  };
  auto close = [&] {
    std::vector<std::uint32_t> ex;
    for (std::uint32_t c : cur.extra)
      if (mark[c] == 2 * id + 2) ex.push_back(c);  // not since moved into the batch
    std::sort(ex.begin(), ex.end());
    cur.extra = std::move(ex);
    cur.packed = true;
    cur.base = cur.first;
    cur.span = static_cast<std::uint32_t>(own + extra);
    cur.start.assign(cells, 0);
    cur.cell_count.assign(cells, 0);
    std::uint32_t at = cur.first + cur.count;  // starts are offset by first (= base)
    for (std::size_t c = 0; c < cells; ++c)
      if (mark[c] == 2 * id + 1) {
        cur.start[c] = start[c];
        cur.cell_count[c] = count[c];
      }
    for (std::uint32_t c : cur.extra) {
      cur.start[c] = at;
      cur.cell_count[c] = count[c];
      at += count[c];
    }
    out.push_back(std::move(cur));
    cur = Batch();
    ++id;
    own = extra = 0;
  };
  for (std::size_t c = 0; c < cells; ++c) {
    block_of(c);
    for (int attempt = 0; attempt < 2; ++attempt) {
      // Points the window gains (new extra cells) and the batch gains if c joins.
      std::uint64_t add_extra = 0;
      const bool was_extra = mark[c] == 2 * id + 2;
      for (std::uint32_t d : block)
        if (d != c && mark[d] != 2 * id + 1 && mark[d] != 2 * id + 2) add_extra += count[d];
      const std::uint64_t new_own = own + count[c];
      const std::uint64_t new_extra = extra + add_extra - (was_extra ? count[c] : 0);
      if (new_own + new_extra <= cap_window && new_own <= cap_out) {
        if (own == 0) cur.first = start[c];
        mark[c] = 2 * id + 1;
        for (std::uint32_t d : block)
          if (d != c && mark[d] != 2 * id + 1 && mark[d] != 2 * id + 2) {
            mark[d] = 2 * id + 2;
            cur.extra.push_back(d);
          }
        cur.count += count[c];
        own = new_own;
        extra = new_extra;
        break;
      }
      if (own == 0)
        throw ComputeError(
            "OpenCL: one cell's neighbourhood exceeds the device's largest "
            "buffer (" +
            std::to_string(max_alloc) + " bytes)");
      close();  // then retry c in a fresh batch
    }
  }
  if (own > 0) close();
  return out;
}

bool opencl_available() {
  try {
    return !ocl::list_devices().empty();
  } catch (...) {
    return false;
  }
}

std::unique_ptr<StageBackend> make_opencl_backend(const std::string& device,
                                                  const OpenCLTuning& tuning) {
  return make_opencl_backend(ocl::Context::create(device), tuning);
}

std::unique_ptr<StageBackend> make_opencl_backend(const ComputeContext& context,
                                                  const OpenCLTuning& tuning) {
  return make_opencl_backend(context.cl, tuning);
}

std::unique_ptr<StageBackend> make_opencl_backend(std::shared_ptr<ocl::Context> context,
                                                  const OpenCLTuning& tuning) {
  if (!context) throw ComputeError("OpenCL backend: no context");
  return std::make_unique<OpenCLBackend>(std::move(context), tuning);
}

}  // namespace simfilter::pipeline

namespace simfilter {

std::shared_ptr<ComputeContext> make_compute_context(const std::string& device) {
  return std::make_shared<ComputeContext>(ocl::Context::create(device));
}

}  // namespace simfilter
