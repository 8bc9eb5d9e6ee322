// test_opencl_tiles.cpp: the tiled ball kernels of MCM, normals, frames and the bilateral step (up
// to 16 points of a cell per work-item, their sums on vector lanes), and their per-point forms,
// give the reference's bits where the tiling has its own code paths: cells of more than one tile,
// tiles whose shared candidate list overflows, balls larger than the per-point member cache,
// isolated points, and points on the grid's border.
#include <cstring>
#include <string>

#include "test_opencl_support.hpp"

namespace {

using namespace ocl_test;
using simfilter::Octree;

// A noisy cube surface, a dense clump (balls of ~600 points: past both the member cache and the
// tile's candidate list), and scattered points far from everything (isolated balls).
Cloud clumped_cloud(std::uint32_t seed) {
  Cloud c = noisy_cube(6000, 0.0087f, seed);
  std::mt19937 rng(seed);
  std::normal_distribution<float> clump(0.0f, 0.01f);
  for (int k = 0; k < 600; ++k) {
    c.x.push_back(0.5f + clump(rng));
    c.y.push_back(0.1f + clump(rng));
    c.z.push_back(-0.2f + clump(rng));
  }
  std::uniform_real_distribution<float> far(2.0f, 3.0f);
  for (int k = 0; k < 40; ++k) {
    c.x.push_back(far(rng));
    c.y.push_back(far(rng));
    c.z.push_back(far(rng));
  }
  return c;
}

void expect_same(const std::vector<float>& a, const std::vector<float>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  std::size_t diff = 0;
  for (std::size_t k = 0; k < a.size(); ++k) diff += std::memcmp(&a[k], &b[k], sizeof(float)) != 0;
  EXPECT_EQ(diff, 0u) << what << ": points whose bits differ";
}

// The three coordinates of one vector field, each compared and named on its own.
using Field = std::vector<float> Buffers::*;
void expect_same_xyz(const Buffers& r, const Buffers& o, Field x, Field y, Field z,
                     const std::string& what) {
  expect_same(r.*x, o.*x, (what + " x").c_str());
  expect_same(r.*y, o.*y, (what + " y").c_str());
  expect_same(r.*z, o.*z, (what + " z").c_str());
}

// Every ball stage against the reference, bit for bit, with the kernels dispatched one way.
void expect_ball_stages_give_the_reference_bits(bool tiles) {
  const std::uint32_t seed = 41;
  SCOPED_TRACE("seed " + std::to_string(seed) +
               (tiles ? ", tiled kernels" : ", per-point kernels"));
  const Cloud c = clumped_cloud(seed);
  auto ref = simfilter::pipeline::make_reference_backend();
  simfilter::pipeline::OpenCLTuning tuning;
  tuning.tiles = tiles;
  auto ocl = simfilter::pipeline::make_opencl_backend(shared_context(), tuning);
  StageParams sp;
  sp.radius = simfilter::estimate_radius(c.x.data(), c.y.data(), c.z.data(), c.size(), 30);
  Buffers b = input_buffers(c);
  Octree tree;
  std::size_t largest_cell = 0, isolated = 0;
  for (int it = 0; it < 3; ++it) {
    tree.build(b.sx.data(), b.sy.data(), b.sz.data(), b.n, sp.radius, 1);
    b.permute(tree.order());
    for (auto k : tree.cell_count()) largest_cell = std::max<std::size_t>(largest_cell, k);
    Buffers r = b, o = b;
    ref->mcm_step(tree, sp, r);
    ocl->mcm_step(tree, sp, o);
    SCOPED_TRACE("step " + std::to_string(it));
    expect_same_xyz(r, o, &Buffers::sx, &Buffers::sy, &Buffers::sz, "smooth");
    EXPECT_EQ(r.flags, o.flags);
    b = r;
  }
  for (auto f : b.flags) isolated += (f & SF_FLAG_ISOLATED_MCM) != 0;
  // The cloud exercises what it is meant to: cells of several tiles, isolated points.
  EXPECT_GT(largest_cell, 256u);
  EXPECT_GE(isolated, 30u);

  // The ball PCA of normals, then the normal covariance of frames, on the smoothed cloud.
  tree.build(b.sx.data(), b.sy.data(), b.sz.data(), b.n, sp.radius, 1);
  b.permute(tree.order());
  for (auto* v : {&b.nx, &b.ny, &b.nz, &b.t1x, &b.t1y, &b.t1z}) v->assign(b.n, 0.f);
  sp.orientation = simfilter::NormalOrientation::AwayFromCentroid;
  Buffers rn = b, on = b;
  ref->normals(tree, sp, rn);
  ocl->normals(tree, sp, on);
  expect_same_xyz(rn, on, &Buffers::nx, &Buffers::ny, &Buffers::nz, "normal");
  EXPECT_EQ(rn.flags, on.flags) << "normals";
  Buffers rf = rn, of = rn;
  ref->frames(tree, sp, rf);
  ocl->frames(tree, sp, of);
  expect_same_xyz(rf, of, &Buffers::t1x, &Buffers::t1y, &Buffers::t1z, "t1");
  EXPECT_EQ(rf.flags, of.flags) << "frames";
  // One bilateral step (the smooth base where MCM stops early) on the same tree.
  sp.sigma_d = sp.radius / 2;
  sp.sigma_n = sp.radius / 20;
  Buffers rb = b, ob = b;
  for (auto* v : {&rb.ox, &rb.oy, &rb.oz, &ob.ox, &ob.oy, &ob.oz}) v->assign(b.n, 0.f);
  ref->bilateral_step(tree, sp, rb);
  ocl->bilateral_step(tree, sp, ob);
  expect_same_xyz(rb, ob, &Buffers::ox, &Buffers::oy, &Buffers::oz, "bilateral");
  EXPECT_EQ(rb.flags, ob.flags) << "bilateral";
  // The same step keeping the sides apart: input normals (the oriented PCA normals) facing both
  // ways, every third point flipped, and some zero.
  Buffers rs = b, os = b;
  for (Buffers* x : {&rs, &os}) {
    for (auto* v : {&x->ox, &x->oy, &x->oz}) v->assign(b.n, 0.f);
    x->inx = rn.nx, x->iny = rn.ny, x->inz = rn.nz;
    for (std::size_t k = 0; k < b.n; k += 3)
      x->inx[k] = -x->inx[k], x->iny[k] = -x->iny[k], x->inz[k] = -x->inz[k];
    for (std::size_t k = 1; k < b.n; k += 97) x->inx[k] = x->iny[k] = x->inz[k] = 0.f;
  }
  sp.sides = true;
  ref->bilateral_step(tree, sp, rs);
  ocl->bilateral_step(tree, sp, os);
  sp.sides = false;
  expect_same_xyz(rs, os, &Buffers::ox, &Buffers::oy, &Buffers::oz, "bilateral, sides");
  EXPECT_EQ(rs.flags, os.flags) << "bilateral, sides";
  // Over the points with a ball (the clump's radius leaves most of the cube's isolated).
  std::size_t balls = 0, moved = 0, zero = 0, whole = 0;
  for (std::size_t k = 0; k < b.n; ++k) {
    if (rb.flags[k] & SF_FLAG_BILATERAL) continue;
    ++balls;
    moved += rs.ox[k] != rb.ox[k] || rs.oy[k] != rb.oy[k] || rs.oz[k] != rb.oz[k];
    if (k % 97 != 1) continue;
    ++zero;
    whole += rs.ox[k] == rb.ox[k] && rs.oy[k] == rb.oy[k] && rs.oz[k] == rb.oz[k];
  }
  EXPECT_GT(moved, balls / 2) << "of " << balls << " points: the sides moved them otherwise";
  EXPECT_GT(zero, 5u);
  // A zero input normal agrees with no other point (fewer than 1 / SF_SIDE_TRUST of them): the
  // step averages the whole ball, as without the sides.
  EXPECT_EQ(whole, zero) << "points with a zero input normal";
  std::size_t no_frame = 0;
  for (auto f : rn.flags) no_frame += (f & SF_FLAG_ISOLATED) != 0;
  EXPECT_GE(no_frame, 30u) << "isolated balls in the normals stage";
}

TEST(OpenCLTiles, TiledBallSumsGiveTheReferenceBits) {
  OCL_REQUIRE_DEVICE();
  expect_ball_stages_give_the_reference_bits(true);
}

// The scalar forms of the tiled kernels (OpenCLTuning::tiles = false), which the tiled ones must
// match lane by lane, keep the reference's bits too.
TEST(OpenCLTiles, PerPointKernelsGiveTheReferenceBits) {
  OCL_REQUIRE_DEVICE();
  expect_ball_stages_give_the_reference_bits(false);
}

}  // namespace
