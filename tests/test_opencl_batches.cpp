// test_opencl_batches.cpp: splitting a stage into batches (when a buffer would exceed the
// device's largest allocation) changes nothing: the batch plan covers every point with every
// neighbour it needs, and batched stages give the same bits as one batch.
#include <set>

#include "test_opencl_support.hpp"

namespace {

using namespace ocl_test;
using simfilter::Octree;
using simfilter::pipeline::plan_batches;
using simfilter::pipeline::StageBatch;

// Every point in exactly one batch, in order; each batch's window holds the block of every
// one of its cells, and no buffer exceeds the limit.
void check_plan(const Octree& tree, int hw, std::size_t window_elem, std::size_t out_elem,
                std::uint64_t max_alloc, std::size_t min_batches) {
  const std::vector<StageBatch> plan = plan_batches(tree, hw, window_elem, out_elem, max_alloc);
  SCOPED_TRACE("hw " + std::to_string(hw) + " max_alloc " + std::to_string(max_alloc));
  ASSERT_GE(plan.size(), min_batches);
  std::uint32_t next = 0;
  for (const StageBatch& b : plan) {
    ASSERT_EQ(b.first, next);
    next += b.count;
    ASSERT_TRUE(b.packed);
    EXPECT_LE(static_cast<std::uint64_t>(b.span) * window_elem, max_alloc);
    EXPECT_LE(static_cast<std::uint64_t>(b.count) * out_elem, max_alloc);
    // The window's cells: those with a non-empty remapped entry; their sizes add up to span.
    std::uint64_t in_window = 0;
    for (std::size_t c = 0; c < tree.num_cells(); ++c) {
      if (!b.cell_count[c]) continue;
      EXPECT_EQ(b.cell_count[c], tree.cell_count()[c]);
      in_window += b.cell_count[c];
    }
    EXPECT_EQ(in_window, b.span);
    // Every block cell of every output point is in the window.
    std::vector<std::uint32_t> block;
    for (std::uint32_t s = b.first; s < b.first + b.count; s += 7) {
      block.clear();
      tree.block_cells(tree.sorted_x()[s], tree.sorted_y()[s], tree.sorted_z()[s], hw, block);
      for (auto c : block) ASSERT_EQ(b.cell_count[c], tree.cell_count()[c]) << "slot " << s;
    }
  }
  EXPECT_EQ(next, tree.num_points());
}

TEST(OpenCLBatches, PlanCoversEveryNeighbourhood) {
  const Cloud c = noisy_cube(12000, 0.0087f, 21);
  const float r = simfilter::estimate_radius(c.x.data(), c.y.data(), c.z.data(), c.size(), 30);
  Octree tree;
  tree.build(c.x.data(), c.y.data(), c.z.data(), c.size(), r, 1);
  const std::size_t n = tree.num_points();
  // Whole cloud fits: one identity batch.
  const auto one = plan_batches(tree, 1, 4, 4, 4 * n);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_FALSE(one[0].packed);
  EXPECT_EQ(one[0].count, n);
  check_plan(tree, 1, 4, 4, 4 * n / 6, 6);    // float windows: at least 6 batches
  check_plan(tree, 1, 4, 64, 64 * n / 5, 5);  // descriptor outputs
  check_plan(tree, 2, 64, 4, 64 * n / 2, 2);  // descriptor windows, wider search block
  EXPECT_THROW(plan_batches(tree, 1, 4, 4, 16), simfilter::ComputeError);
}

// Runs one stage with the given backend on a copy of the input.
template <class Fn>
Buffers run(Fn fn, StageBackend& be, const Octree& tree, const StageParams& sp, const Buffers& in) {
  Buffers b = in;
  (be.*fn)(tree, sp, b);
  return b;
}

void expect_same_bits(const Buffers& a, const Buffers& b, const std::string& stage) {
  SCOPED_TRACE(stage);
  EXPECT_EQ(a.flags, b.flags);
  EXPECT_EQ(a.ncand, b.ncand);
  auto same = [&](const std::vector<float>& u, const std::vector<float>& v, const char* name) {
    ASSERT_EQ(u.size(), v.size()) << name;
    if (u.empty()) return;  // a stage's buffers not filled yet: nothing to compare (no null memcmp)
    EXPECT_EQ(0, std::memcmp(u.data(), v.data(), u.size() * sizeof(float))) << name;
  };
  same(a.sx, b.sx, "s");
  same(a.sy, b.sy, "s");
  same(a.sz, b.sz, "s");
  same(a.nx, b.nx, "n");
  same(a.ny, b.ny, "n");
  same(a.nz, b.nz, "n");
  same(a.t1x, b.t1x, "t1");
  same(a.t1y, b.t1y, "t1");
  same(a.t1z, b.t1z, "t1");
  same(a.desc, b.desc, "desc");
  same(a.ox, b.ox, "o");
  same(a.oy, b.oy, "o");
  same(a.oz, b.oz, "o");
  same(a.wsum, b.wsum, "wsum");
}

TEST(OpenCLBatches, BatchedStagesGiveTheSameBits) {
  OCL_REQUIRE_DEVICE();
  const Cloud c = noisy_cube(12000, 0.0087f, 21);
  auto whole = simfilter::pipeline::make_opencl_backend(shared_context());
  // The trace's "reference" is the unbatched OpenCL backend; each stage's input below is the
  // previous stage's output (normals and bilateral are idempotent on their own output).
  const PipelineTrace t = trace_pipeline(c, *whole, *whole, 1, 4, false);
  const std::size_t n = c.size();
  auto limited = [&](std::uint64_t bytes) {
    simfilter::pipeline::OpenCLTuning tu;
    tu.max_alloc = bytes;
    return simfilter::pipeline::make_opencl_backend(shared_context(), tu);
  };
  // Every float buffer split in >= 6, unless the cell table (8 bytes a cell, which must fit one
  // buffer) needs more: cells of edge r hold only a few points each. Still split in >= 2.
  std::uint64_t table = 0;
  for (const Octree* o : {&t.mcm_tree[0], &t.smooth_tree, &t.noisy_tree})
    table = std::max<std::uint64_t>(table, 8 * o->num_cells());
  const std::uint64_t float_limit = std::max<std::uint64_t>(4 * n / 6, table);
  ASSERT_LE(float_limit, 4 * n / 2) << "the float buffers would not be split";
  auto floats = limited(float_limit);
  auto descs = limited(64 * n / 3);  // descriptor buffers (16 floats a point) split in >= 3
  StageParams sp = t.sp;
  const Octree& mt = t.mcm_tree[0];
  Buffers in = t.mcm[0].ref;
  in.sx = mt.sorted_x(), in.sy = mt.sorted_y(), in.sz = mt.sorted_z();
  in.flags.assign(n, 0);
  expect_same_bits(t.mcm[0].ref, run(&StageBackend::mcm_step, *floats, mt, sp, in), "mcm");
  sp.mcm_inverse_density = true;
  expect_same_bits(run(&StageBackend::mcm_step, *whole, mt, sp, in),
                   run(&StageBackend::mcm_step, *floats, mt, sp, in), "mcm inverse density");
  sp.mcm_taper = 0.05f;  // the ball-boundary taper, with and without inverse density
  expect_same_bits(run(&StageBackend::mcm_step, *whole, mt, sp, in),
                   run(&StageBackend::mcm_step, *floats, mt, sp, in), "mcm taper, inverse density");
  sp.mcm_inverse_density = false;
  expect_same_bits(run(&StageBackend::mcm_step, *whole, mt, sp, in),
                   run(&StageBackend::mcm_step, *floats, mt, sp, in), "mcm taper");
  sp = t.sp;
  const Octree& st = t.smooth_tree;
  expect_same_bits(t.normals.ref, run(&StageBackend::normals, *floats, st, sp, t.normals.ref),
                   "normals");
  expect_same_bits(t.frames.ref, run(&StageBackend::frames, *floats, st, sp, t.normals.ref),
                   "frames");
  expect_same_bits(t.descriptors.ref, run(&StageBackend::descriptors, *descs, st, sp, t.frames.ref),
                   "descriptors");
  expect_same_bits(t.similarity.ref,
                   run(&StageBackend::similarity, *descs, st, sp, t.descriptors.ref), "similarity");
  expect_same_bits(t.bilateral.ref,
                   run(&StageBackend::bilateral_step, *floats, t.noisy_tree, sp, t.bilateral.ref),
                   "bilateral");
}

}  // namespace
