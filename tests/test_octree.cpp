// test_octree.cpp: Morton header, level choice, build invariants and queries against brute force.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <limits>
#include <random>
#include <simfilter/octree.hpp>

#include "common/sf_morton.h"
#include "octree/octree_internal.hpp"
#include "test_octree_support.hpp"

using namespace octree_check;
using simfilter::Octree;

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();
}  // namespace

TEST(OctreeMorton, EncodeDecodeRoundTrip) {
  const std::uint32_t seed = 11;
  std::mt19937 rng(seed);
  for (int i = 0; i < 20000; ++i) {
    const sf_uint a = rng() & SF_MORTON_AXIS_MASK, b = rng() & SF_MORTON_AXIS_MASK,
                  c = rng() & SF_MORTON_AXIS_MASK;
    const sf_ulong k = sf_morton_encode(a, b, c);
    ASSERT_EQ(sf_morton_decode_x(k), a) << "seed " << seed;
    ASSERT_EQ(sf_morton_decode_y(k), b) << "seed " << seed;
    ASSERT_EQ(sf_morton_decode_z(k), c) << "seed " << seed;
    // Interleaving by definition: bit j of axis a lands on bit 3j + a.
    sf_ulong want = 0;
    for (int j = 0; j < 21; ++j)
      want |= (sf_ulong)((a >> j) & 1u) << (3 * j) | (sf_ulong)((b >> j) & 1u) << (3 * j + 1) |
              (sf_ulong)((c >> j) & 1u) << (3 * j + 2);
    ASSERT_EQ(k, want);
  }
  EXPECT_EQ(sf_morton_encode(1, 0, 0), 1u);
  EXPECT_EQ(sf_morton_encode(0, 1, 0), 2u);
  EXPECT_EQ(sf_morton_encode(0, 0, 1), 4u);
  EXPECT_EQ(sf_morton_encode(SF_MORTON_AXIS_MASK, SF_MORTON_AXIS_MASK, SF_MORTON_AXIS_MASK),
            (sf_ulong(1) << 63) - 1u);
}

TEST(OctreeMorton, CellCoordClampsNegativesNaNAndTop) {
  const float mn = -2.f, inv = 4.f;  // cells of 0.25 from -2
  const sf_uint dim = 16;
  EXPECT_EQ(sf_cell_coord(-2.f, mn, inv, dim), 0u);
  EXPECT_EQ(sf_cell_coord(-1.76f, mn, inv, dim), 0u);
  EXPECT_EQ(sf_cell_coord(-1.75f, mn, inv, dim), 1u);
  EXPECT_EQ(sf_cell_coord(-1.5f, mn, inv, dim), 2u);
  EXPECT_EQ(sf_cell_coord(1.99f, mn, inv, dim), 15u);
  EXPECT_EQ(sf_cell_coord(2.f, mn, inv, dim), 15u);  // the top face belongs to the last cell
  EXPECT_EQ(sf_cell_coord(100.f, mn, inv, dim), 15u);
  EXPECT_EQ(sf_cell_coord(-3.f, mn, inv, dim), 0u);  // below: clamped, not wrapped
  EXPECT_EQ(sf_cell_coord(-1e30f, mn, inv, dim), 0u);
  EXPECT_EQ(sf_cell_coord(kNaN, mn, inv, dim), 0u);
  EXPECT_EQ(sf_cell_coord(-kInf, mn, inv, dim), 0u);
  EXPECT_EQ(sf_cell_coord(kInf, mn, inv, dim), 15u);
  EXPECT_EQ(sf_cell_coord(5.f, 0.f, 1.f, 1u << 21), 5u);
  EXPECT_EQ(sf_cell_coord(3e6f, 0.f, 1.f, 1u << 21), (1u << 21) - 1u);
}

TEST(OctreeMorton, Dist2IsEvaluatedInFixedOrder) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1000.f, 1000.f);
  for (int i = 0; i < 10000; ++i) {
    const float a[3] = {u(rng), u(rng), u(rng)}, b[3] = {u(rng), u(rng), u(rng)};
    volatile float dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    volatile float xx = dx * dx, yy = dy * dy, zz = dz * dz;
    volatile float s = xx + yy;
    const float want = s + zz;
    ASSERT_EQ(sf_dist2(a[0], a[1], a[2], b[0], b[1], b[2]), want) << "seed 5, i " << i;
    ASSERT_EQ(sf_dist2(b[0], b[1], b[2], a[0], a[1], a[2]), want);  // negation is exact
  }
}

TEST(OctreeGrid, DeepestLevelWithCellEdgeAtLeastR) {
  const float lo[3] = {-1.f, -0.5f, 0.f}, hi[3] = {3.f, 0.5f, 1.f};  // extent 4 along x
  for (float r : {0.001f, 0.01f, 0.0312f, 0.03125f, 0.1f, 0.5f, 1.f, 2.f, 3.99f, 4.f}) {
    const auto g = simfilter::octree_detail::choose_grid(lo, hi, true, r);
    SCOPED_TRACE("r=" + std::to_string(r));
    EXPECT_GE(g.cell, r);
    EXPECT_LE(g.level, 21);
    EXPECT_EQ(g.dim, 1u << g.level);
    EXPECT_EQ(g.min[0], -1.f);
    EXPECT_EQ(g.min[1], -0.5f);
    EXPECT_EQ(g.min[2], 0.f);
    EXPECT_GE(static_cast<double>(g.cell) * g.dim, 4.0);  // the cube encloses the box
    if (g.level < 21 && r <= 4.f) {
      // One level deeper the cell would be smaller than r (up to the rounding margin).
      const double deeper = g.cell / 2.0;
      EXPECT_LT(deeper, r * (1.0 + simfilter::octree_detail::rounding_margin(g.level + 1)));
    }
    EXPECT_EQ(g.cell * g.inv_cell, 1.f);
  }
  // Away from the margin the level is exactly log2(E / r) rounded down.
  EXPECT_EQ(simfilter::octree_detail::choose_grid(lo, hi, true, 0.1f).level, 5);  // 4/32=0.125
  EXPECT_EQ(simfilter::octree_detail::choose_grid(lo, hi, true, 0.2f).level, 4);  // 4/16=0.25
  EXPECT_EQ(simfilter::octree_detail::choose_grid(lo, hi, true, 1e-9f).level, 21);
}

TEST(OctreeGrid, DegenerateBoxes) {
  using simfilter::octree_detail::choose_grid;
  const float p[3] = {1.f, 2.f, 3.f};
  // A single point / all identical: one cell that holds a ball of radius r.
  auto g = choose_grid(p, p, true, 0.5f);
  EXPECT_EQ(g.level, 0);
  EXPECT_EQ(g.dim, 1u);
  EXPECT_GE(g.cell, 0.5f);
  g = choose_grid(p, p, true, 0.f);
  EXPECT_EQ(g.level, 0);
  EXPECT_GT(g.cell, 0.f);
  // No point at all.
  g = choose_grid(p, p, false, 0.5f);
  EXPECT_EQ(g.level, 0);
  EXPECT_GE(g.cell, 0.5f);
  // A line and a flat box: the largest extent sets the cube.
  const float lo[3] = {0.f, 5.f, 5.f}, hi[3] = {8.f, 5.f, 5.f};
  g = choose_grid(lo, hi, true, 0.99f);
  EXPECT_EQ(g.level, 3);
  EXPECT_EQ(g.cell, 1.f);
  // A cell edge of exactly r is refused: float rounding of cell coordinates needs a margin.
  EXPECT_EQ(choose_grid(lo, hi, true, 1.f).level, 2);
  const float flo[3] = {0.f, 0.f, 0.f}, fhi[3] = {8.f, 4.f, 1e-6f};
  g = choose_grid(flo, fhi, true, 0.49f);
  EXPECT_EQ(g.level, 4);
  // r larger than the box: level 0 with a cell of at least r.
  g = choose_grid(flo, fhi, true, 100.f);
  EXPECT_EQ(g.level, 0);
  EXPECT_GE(g.cell, 100.f);
}

TEST(OctreeBuild, InvariantsAndQueriesUniformVolume) {
  const std::uint32_t seed = 1234;
  Points p = uniform_cube(4000, seed);
  const float r = 0.12f;
  Octree oct;
  oct.build(p.x.data(), p.y.data(), p.z.data(), p.size(), r, 1);
  SCOPED_TRACE("seed " + std::to_string(seed));
  expect_consistent(oct, p);
  EXPECT_GE(oct.grid().cell, r);
  EXPECT_EQ(oct.halfwidth_for(r), 1);
  expect_queries_match(oct, p, every(p, 7), r, "uniform at its points");
  expect_queries_match(oct, p, uniform_cube(300, seed + 1, -1.3f, 1.3f), r, "uniform elsewhere");
  expect_queries_match(oct, p, every(p, 31), r / 3, "smaller radius");
  expect_queries_match(oct, p, every(p, 31), 2.5f * r, "larger radius");
  // Every ball holds its own centre.
  std::vector<std::uint32_t> b;
  for (std::size_t i = 0; i < p.size(); i += 13) {
    b.clear();
    oct.ball(p.x[i], p.y[i], p.z[i], r, b);
    EXPECT_NE(std::find(b.begin(), b.end(), oct.rank()[i]), b.end()) << i;
  }
}

TEST(OctreeBuild, InvalidPointsAreNotIndexed) {
  Points p = uniform_cube(1000, 77);
  p.x[3] = kNaN;
  p.y[10] = kInf;
  p.z[500] = -kInf;
  p.x[999] = kNaN;
  Octree oct;
  oct.build(p.x.data(), p.y.data(), p.z.data(), p.size(), 0.2f, 1);
  expect_consistent(oct, p);
  EXPECT_EQ(oct.num_points(), 996u);
  expect_queries_match(oct, p, every(p, 5), 0.2f, "with invalid points");
  // A NaN query position finds nothing.
  std::vector<std::uint32_t> b;
  oct.ball(kNaN, 0.f, 0.f, 0.2f, b);
  EXPECT_TRUE(b.empty());
}

TEST(OctreeBuild, StableSortMatchesStdStableSort) {
  // Many equal keys: a coarse grid over many points.
  Points p = uniform_cube(20000, 99);
  Octree oct;
  oct.build(p.x.data(), p.y.data(), p.z.data(), p.size(), 0.4f, 2);
  std::vector<std::uint32_t> idx(p.size());
  for (std::uint32_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::stable_sort(idx.begin(), idx.end(), [&](std::uint32_t a, std::uint32_t b) {
    return oct.key_of(p.x[a], p.y[a], p.z[a]) < oct.key_of(p.x[b], p.y[b], p.z[b]);
  });
  EXPECT_EQ(oct.order(), idx);
}

TEST(OctreeBuild, TwoThreadsGiveTheSameArraysAsOne) {
  // Large enough for the build to split its work between threads.
  const std::uint32_t seed = 4242;
  Points p = uniform_cube(300000, seed);
  p.x[17] = kNaN;
  for (float r : {0.05f, 0.0005f}) {  // packed keys (15 bits) and unpacked (36 bits)
    Octree one, two;
    one.build(p.x.data(), p.y.data(), p.z.data(), p.size(), r, 1);
    two.build(p.x.data(), p.y.data(), p.z.data(), p.size(), r, 2);
    SCOPED_TRACE("seed " + std::to_string(seed) + " r " + std::to_string(r));
    EXPECT_EQ(one.grid().level, two.grid().level);
    EXPECT_EQ(one.order(), two.order());
    EXPECT_EQ(one.rank(), two.rank());
    EXPECT_EQ(one.point_keys(), two.point_keys());
    EXPECT_EQ(one.sorted_x(), two.sorted_x());
    EXPECT_EQ(one.sorted_y(), two.sorted_y());
    EXPECT_EQ(one.sorted_z(), two.sorted_z());
    EXPECT_EQ(one.point_cell(), two.point_cell());
    EXPECT_EQ(one.cell_keys(), two.cell_keys());
    EXPECT_EQ(one.cell_start(), two.cell_start());
    EXPECT_EQ(one.cell_count(), two.cell_count());
    expect_consistent(two, p);
  }
}

TEST(OctreeEstimate, RadiusHoldsKPointsOnAverage) {
  const std::uint32_t seed = 321;
  Points p = uniform_cube(50000, seed);
  const float r = simfilter::estimate_radius(p.x.data(), p.y.data(), p.z.data(), p.size(), 30);
  EXPECT_EQ(r, simfilter::estimate_radius(p.x.data(), p.y.data(), p.z.data(), p.size(), 30));
  Octree oct;
  oct.build(p.x.data(), p.y.data(), p.z.data(), p.size(), r);
  std::vector<std::uint32_t> b;
  double total = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    b.clear();
    oct.ball(p.x[i], p.y[i], p.z[i], r, b);
    total += static_cast<double>(b.size());
  }
  const double mean = total / static_cast<double>(p.size());
  EXPECT_NEAR(mean, 30.0, 1.5) << "seed " << seed << " r " << r;
}
