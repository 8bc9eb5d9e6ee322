// test_octree.cpp: Morton header, level choice, build invariants and queries against brute force.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <limits>
#include <random>
#include <simfilter/cloud.hpp>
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

TEST(OctreeGrid, CellEdgeTracksRAtTheShallowestCoveringLevel) {
  using simfilter::octree_detail::rounding_margin;
  const float lo[3] = {-1.f, -0.5f, 0.f}, hi[3] = {3.f, 0.5f, 1.f};  // extent 4 along x
  for (float r : {0.001f, 0.01f, 0.0312f, 0.03125f, 0.1f, 0.5f, 1.f, 2.f, 3.99f, 4.f}) {
    const auto g = simfilter::octree_detail::choose_grid(lo, hi, true, r);
    SCOPED_TRACE("r=" + std::to_string(r));
    EXPECT_LE(g.level, 21);
    EXPECT_EQ(g.dim, 1u << g.level);
    // The cube encloses the box, centred on it.
    const double side = static_cast<double>(g.cell) * g.dim;
    EXPECT_GE(side, 4.0);
    const float want_lo[3] = {-1.f, -0.5f, 0.f}, want_hi[3] = {3.f, 0.5f, 1.f};
    for (int a = 0; a < 3; ++a) {
      EXPECT_LE(g.min[a], want_lo[a]);
      EXPECT_NEAR(g.min[a] + 0.5 * side, 0.5 * (want_lo[a] + want_hi[a]), 1e-6 * side) << a;
    }
    // The edge is r plus the rounding margin (and a float step), whatever the box size...
    EXPECT_GE(static_cast<double>(g.cell), r * (1.0 + rounding_margin(g.level)));
    EXPECT_LE(static_cast<double>(g.cell), r * (1.0 + 3.0 * rounding_margin(g.level)) + 1e-12);
    // ...at the shallowest level whose cells cover the box.
    if (g.level > 0) {
      EXPECT_LT(static_cast<double>(g.cell) * (g.dim / 2), 4.0);
    }
    EXPECT_EQ(g.cell * g.inv_cell, 1.f);
  }
  // h / r does not depend on the cloud's extent (it did with a power-of-two split of the box).
  for (float e : {1.f, 1.3f, 1.7f, 2.f, 3.1f}) {
    const float ehi[3] = {e, e, e}, zero[3] = {0.f, 0.f, 0.f};
    const auto g = simfilter::octree_detail::choose_grid(zero, ehi, true, 0.01f);
    EXPECT_NEAR(g.cell / 0.01f, 1.0, 3e-3) << "extent " << e;
  }
  EXPECT_EQ(simfilter::octree_detail::choose_grid(lo, hi, true, 0.1f).level, 6);  // 64 x 0.1 >= 4
  EXPECT_EQ(simfilter::octree_detail::choose_grid(lo, hi, true, 0.2f).level, 5);  // 32 x 0.2 >= 4
  // r too small for 2^21 cells: the deepest level, with an edge above r.
  const auto tiny = simfilter::octree_detail::choose_grid(lo, hi, true, 1e-9f);
  EXPECT_EQ(tiny.level, 21);
  EXPECT_GE(tiny.cell, 1e-9f);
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
  g = choose_grid(lo, hi, true, 1.f);
  EXPECT_EQ(g.level, 3);  // 8 cells of edge r (1 + margin) cover 8
  // A cell edge of exactly r is refused: float rounding of cell coordinates needs a margin.
  EXPECT_GT(g.cell, 1.f);
  const float flo[3] = {0.f, 0.f, 0.f}, fhi[3] = {8.f, 4.f, 1e-6f};
  g = choose_grid(flo, fhi, true, 0.49f);
  EXPECT_EQ(g.level, 5);  // 16 x 0.49 < 8 <= 32 x 0.49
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

namespace {

// Ball and candidate queries of every point (and of a few positions off the cloud) against
// brute force, plus the structural invariants.
void check_cloud(const Points& p, float r, const std::string& what, int threads = 1) {
  Octree oct;
  oct.build(p.x.data(), p.y.data(), p.z.data(), p.size(), r, threads);
  SCOPED_TRACE(what);
  expect_consistent(oct, p);
  Points q = every(p, std::max<std::size_t>(1, p.size() / 400));
  q.add(0.f, 0.f, 0.f);
  q.add(-1e3f, 2e3f, 0.5f);
  expect_queries_match(oct, p, q, r, what);
}

}  // namespace

TEST(OctreeDegenerate, AllPointsIdentical) {
  Points p;
  for (int i = 0; i < 500; ++i) p.add(0.3f, -7.f, 2.f);
  p.add(kNaN, 0.f, 0.f);
  check_cloud(p, 0.1f, "identical r=0.1");
  check_cloud(p, 0.f, "identical r=0");
  Octree oct;
  oct.build(p.x.data(), p.y.data(), p.z.data(), p.size(), 0.1f);
  EXPECT_EQ(oct.num_cells(), 1u);
  // One cell at level 0: no directory shift, so a key of all ones is the largest lookup; it is
  // no cell's (and once read before the directory).
  EXPECT_EQ(oct.find_cell(oct.cell_keys()[0]), 0u);
  EXPECT_EQ(oct.find_cell(~std::uint64_t{0}), Octree::kNone);
  EXPECT_EQ(oct.cell_count()[0], 500u);
  std::vector<std::uint32_t> b;
  oct.ball(0.3f, -7.f, 2.f, 0.f, b);  // r = 0 still holds the identical points (inclusive)
  EXPECT_EQ(b.size(), 500u);
  EXPECT_EQ(simfilter::estimate_radius(p.x.data(), p.y.data(), p.z.data(), p.size(), 30), 0.f);
  EXPECT_EQ(simfilter::estimate_spacing(p.x.data(), p.y.data(), p.z.data(), p.size()), 0.f);
}

// A few coincident clusters (a file of six distinct normals read as points, say): the balls do
// not shrink with the radius, the estimate is 0 (every ball at r = 0 already holds > k points),
// and the exact pass runs on a bounded sample instead of every cluster pair.
TEST(OctreeDegenerate, CoincidentClustersGiveRadiusZero) {
  Points p;
  const float c[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (int i = 0; i < 60000; ++i) p.add(c[i % 6][0], c[i % 6][1], c[i % 6][2]);
  EXPECT_EQ(simfilter::estimate_radius(p.x.data(), p.y.data(), p.z.data(), p.size(), 30), 0.f);
  // Two clusters of 20 points each cannot reach k = 30 at r = 0: the radius must span them.
  Points q;
  for (int i = 0; i < 40; ++i) q.add(i < 20 ? 0.f : 1.f, 0.f, 0.f);
  const float r = simfilter::estimate_radius(q.x.data(), q.y.data(), q.z.data(), q.size(), 30);
  EXPECT_GE(r, 1.f);
  EXPECT_LT(r, 1.0001f);
}

TEST(OctreeDegenerate, AllPointsInOneCell) {
  Points p = uniform_cube(600, 8, 5.f, 5.01f);
  Octree oct;
  oct.build(p.x.data(), p.y.data(), p.z.data(), p.size(), 1.f);
  EXPECT_EQ(oct.grid().level, 0);
  EXPECT_EQ(oct.num_cells(), 1u);
  check_cloud(p, 1.f, "one cell r=1 (seed 8)");
  check_cloud(p, 0.004f, "same cloud r=0.004 (seed 8)");
}

TEST(OctreeDegenerate, PointsOnALine) {
  Points diag, axis;
  for (int i = 0; i < 3000; ++i) {
    const float t = static_cast<float>(i) * 0.001f - 1.f;
    diag.add(t, t, t);
    axis.add(2.f, t, -3.f);
  }
  check_cloud(diag, 0.01f, "diagonal line");
  check_cloud(axis, 0.01f, "axis line");
  check_cloud(axis, 0.0005f, "axis line, r below spacing");
}

TEST(OctreeDegenerate, ZeroAndOnePoint) {
  Octree oct;
  oct.build(nullptr, nullptr, nullptr, 0, 0.5f);
  EXPECT_EQ(oct.num_input(), 0u);
  EXPECT_EQ(oct.num_points(), 0u);
  EXPECT_EQ(oct.num_cells(), 0u);
  std::vector<std::uint32_t> b;
  oct.ball(0.f, 0.f, 0.f, 1.f, b);
  oct.candidates(0.f, 0.f, 0.f, 1, b);
  oct.block_cells(0.f, 0.f, 0.f, 1, b);
  EXPECT_TRUE(b.empty());
  EXPECT_EQ(oct.find_cell(0), Octree::kNone);
  EXPECT_EQ(simfilter::estimate_radius(nullptr, nullptr, nullptr, 0), 0.f);
  EXPECT_EQ(simfilter::estimate_spacing(nullptr, nullptr, nullptr, 0), 0.f);

  Points nan_only;
  for (int i = 0; i < 4; ++i) nan_only.add(kNaN, 1.f, 1.f);
  oct.build(nan_only.x.data(), nan_only.y.data(), nan_only.z.data(), nan_only.size(), 0.5f);
  EXPECT_EQ(oct.num_input(), 4u);
  EXPECT_EQ(oct.num_points(), 0u);
  EXPECT_EQ(oct.num_cells(), 0u);
  EXPECT_EQ(oct.rank(), std::vector<std::uint32_t>(4, Octree::kNone));

  Points one;
  one.add(3.f, 4.f, 5.f);
  check_cloud(one, 0.5f, "one point");
  oct.build(one.x.data(), one.y.data(), one.z.data(), 1, 0.5f);
  b.clear();
  oct.ball(3.f, 4.f, 5.f, 0.5f, b);
  EXPECT_EQ(b, std::vector<std::uint32_t>{0u});
  EXPECT_EQ(simfilter::estimate_spacing(one.x.data(), one.y.data(), one.z.data(), 1), 0.f);
}

TEST(OctreeDegenerate, CoordinatesOffsetBy1e6) {
  // Georeferenced-like coordinates: absolute values near 1e6 with centimetre detail, held as
  // float32 relative to the box centre exactly as the pipeline holds them.
  const std::uint32_t seed = 606;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 20.0);
  std::vector<double> ax, ay, az;
  for (int i = 0; i < 5000; ++i) {
    ax.push_back(1e6 + u(rng));
    ay.push_back(2e6 + u(rng));
    az.push_back(1e6 + 0.05 * u(rng));
  }
  const simfilter::PointCloud c = simfilter::make_cloud(ax, ay, az);
  Points p;
  p.x = c.x;
  p.y = c.y;
  p.z = c.z;
  // Relative coordinates keep the centimetres: a 1e6-offset float32 would not.
  EXPECT_LT(std::abs(c.absolute(0, 0) - ax[0]), 1e-5);
  check_cloud(p, 0.4f, "offset 1e6, seed " + std::to_string(seed));
}

TEST(OctreeDegenerate, VeryFlatBox) {
  const std::uint32_t seed = 17;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-5.f, 5.f), t(0.f, 1e-6f);
  Points p;
  for (int i = 0; i < 5000; ++i) {
    const float a = u(rng), b = u(rng), c = t(rng);
    p.add(a, b, c);
  }
  check_cloud(p, 0.25f, "flat box, seed 17");
  check_cloud(p, 0.25f, "flat box, 2 threads, seed 17", 2);
}

TEST(OctreeTies, PointsAtExactlyRAreInside) {
  // A lattice of spacing 1/8 in [0, 2]^3: every coordinate and every squared distance is exact
  // in float, so d2 == r^2 exactly for lattice offsets with i^2 + j^2 + k^2 == 25 (r = 5/8),
  // and many of those sit exactly on cell faces. Counted independently in integers.
  Points p;
  const int m = 17;
  for (int k = 0; k < m; ++k)
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) p.add(i * 0.125f, j * 0.125f, k * 0.125f);
  const float r = 0.625f;
  ASSERT_EQ(sf_dist2(0.f, 0.f, 0.f, 0.375f, 0.5f, 0.f), r * r);
  ASSERT_EQ(sf_dist2(0.f, 0.f, 0.f, 0.625f, 0.f, 0.f), r * r);
  Octree oct;
  oct.build(p.x.data(), p.y.data(), p.z.data(), p.size(), r);
  std::vector<std::uint32_t> b;
  std::size_t ties = 0;
  for (int k = 0; k < m; k += 3)
    for (int j = 0; j < m; j += 2)
      for (int i = 0; i < m; ++i) {
        std::size_t want = 0, want_ties = 0;
        for (int c = 0; c < m; ++c)
          for (int bb = 0; bb < m; ++bb)
            for (int a = 0; a < m; ++a) {
              const int d = (a - i) * (a - i) + (bb - j) * (bb - j) + (c - k) * (c - k);
              want += d <= 25 ? 1 : 0;
              want_ties += d == 25 ? 1 : 0;
            }
        b.clear();
        oct.ball(i * 0.125f, j * 0.125f, k * 0.125f, r, b);
        ASSERT_EQ(b.size(), want) << "lattice point " << i << " " << j << " " << k;
        ties += want_ties;
      }
  EXPECT_GT(ties, 1000u);  // the check above did exercise the ties
  expect_queries_match(oct, p, every(p, 37), r, "lattice");

  // Just outside r: one float step further is excluded, exactly r is included.
  Points two;
  two.add(1.f, 1.f, 1.f);
  two.add(1.f + r, 1.f, 1.f);
  two.add(1.f, 1.f, std::nextafter(1.f + r, 10.f));
  two.add(1.f, 1.f - 0.375f, 1.f - 0.5f);
  oct.build(two.x.data(), two.y.data(), two.z.data(), two.size(), r);
  b.clear();
  oct.ball(1.f, 1.f, 1.f, r, b);
  std::vector<std::uint32_t> in;
  for (auto s : b) in.push_back(oct.order()[s]);
  std::sort(in.begin(), in.end());
  EXPECT_EQ(in, (std::vector<std::uint32_t>{0u, 1u, 3u}));
}

TEST(OctreeBuild, RebuildReusesTheObjectAndMatchesAFreshBuild) {
  Points big = uniform_cube(200000, 1), small = uniform_cube(3000, 2);
  Octree reused;
  reused.build(big.x.data(), big.y.data(), big.z.data(), big.size(), 0.05f, 2);
  reused.build(small.x.data(), small.y.data(), small.z.data(), small.size(), 0.2f, 2);
  Octree fresh;
  fresh.build(small.x.data(), small.y.data(), small.z.data(), small.size(), 0.2f, 1);
  EXPECT_EQ(reused.order(), fresh.order());
  EXPECT_EQ(reused.rank(), fresh.rank());
  EXPECT_EQ(reused.point_keys(), fresh.point_keys());
  EXPECT_EQ(reused.cell_keys(), fresh.cell_keys());
  EXPECT_EQ(reused.cell_start(), fresh.cell_start());
  EXPECT_EQ(reused.cell_count(), fresh.cell_count());
  EXPECT_EQ(reused.point_cell(), fresh.point_cell());
  expect_consistent(reused, small);
  // Releasing the scratch changes nothing visible, and a later build still works.
  reused.release_scratch();
  expect_consistent(reused, small);
  reused.build(big.x.data(), big.y.data(), big.z.data(), big.size(), 0.05f, 2);
  expect_consistent(reused, big);
}

// The definition of estimate_radius, by brute force over every pair, for a cloud small enough
// that every point is sampled: the balls of radius r hold k points on average (k x n together),
// those one float smaller fewer.
void expect_smallest_reaching_k(const Points& p, int k, float r, const std::string& what) {
  auto total = [&](float rr) {
    std::size_t t = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
      for (std::size_t j = 0; j < p.size(); ++j)
        t += sf_dist2(p.x[i], p.y[i], p.z[i], p.x[j], p.y[j], p.z[j]) <= rr * rr ? 1 : 0;
    return t;
  };
  const std::size_t target = static_cast<std::size_t>(k) * p.size();
  EXPECT_GE(total(r), target) << what;
  EXPECT_LT(total(std::nextafter(r, 0.f)), target) << what;
}

TEST(OctreeEstimate, RadiusIsTheSmallestReachingKOnTheSample) {
  // With fewer points than the sample size every point is sampled, so the definition can be
  // checked by brute force: mean count >= k at r, < k one float below.
  const std::uint32_t seed = 55;
  Points p = uniform_cube(1800, seed);
  for (int k : {2, 10, 30}) {
    const float r = simfilter::estimate_radius(p.x.data(), p.y.data(), p.z.data(), p.size(), k);
    expect_smallest_reaching_k(p, k, r, "k " + std::to_string(k) + " seed " + std::to_string(seed));
  }
  EXPECT_EQ(simfilter::estimate_radius(p.x.data(), p.y.data(), p.z.data(), p.size(), 1), 0.f);
}

TEST(OctreeEstimate, RadiusIsTheSameOnAnyThreadCountAndStillTheSmallest) {
  // 4,000 points, all sampled: on 2 and 3 workers the ball counts and distances are split
  // among threads; the radius must be the same float, and still pass the brute-force
  // definition (mean count >= k at r, < k one float below).
  const std::uint32_t seed = 57;
  Points p = uniform_cube(4000, seed);
  const int k = 30;
  const float r1 = simfilter::estimate_radius(p.x.data(), p.y.data(), p.z.data(), p.size(), k,
                                              simfilter::kRadiusSample, simfilter::kRadiusSeed, 1);
  for (int threads : {2, 3, 0})
    EXPECT_EQ(r1,
              simfilter::estimate_radius(p.x.data(), p.y.data(), p.z.data(), p.size(), k,
                                         simfilter::kRadiusSample, simfilter::kRadiusSeed, threads))
        << "threads " << threads << " seed " << seed;
  expect_smallest_reaching_k(p, k, r1, "seed " + std::to_string(seed));
}

TEST(OctreeEstimate, SpacingIsTheMeanNearestNeighbourDistance) {
  const std::uint32_t seed = 66;
  Points p = uniform_cube(1500, seed);
  p.add(p.x[0], p.y[0], p.z[0]);  // a duplicate: nearest distance 0 for both copies
  p.add(40.f, 40.f, 40.f);        // an outlier far from everything
  double sum = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    float best = FLT_MAX;
    for (std::size_t j = 0; j < p.size(); ++j)
      if (j != i) best = std::min(best, sf_dist2(p.x[i], p.y[i], p.z[i], p.x[j], p.y[j], p.z[j]));
    sum += std::sqrt(static_cast<double>(best));
  }
  const double want = sum / static_cast<double>(p.size());
  const float got = simfilter::estimate_spacing(p.x.data(), p.y.data(), p.z.data(), p.size());
  EXPECT_NEAR(got, want, 1e-6 * want) << "seed " << seed;
}

TEST(OctreeSort, RecordsSortStablyForEveryKeyWidthAndSkew) {
  using simfilter::OctreeSortRecord;
  const std::uint32_t seed = 2024;
  std::mt19937_64 rng(seed);
  for (int bits : {3, 12, 13, 21, 24, 30, 36, 63})
    for (int skew = 0; skew < 3; ++skew)
      for (int workers : {1, 2}) {
        const std::size_t n = 40000;
        std::vector<OctreeSortRecord> a(n), b(n);
        const std::uint64_t mask = (std::uint64_t{1} << bits) - 1u;
        for (std::size_t i = 0; i < n; ++i) {
          std::uint64_t k = rng() & mask;
          if (skew == 1) k &= 0xfffu;       // every key in the lowest top-level bucket
          if (skew == 2) k &= mask ^ 0x7u;  // many duplicates
          a[i] = {k, static_cast<std::uint32_t>(i), static_cast<float>(i), 0.f, 0.f};
        }
        std::vector<OctreeSortRecord> want = a;
        std::stable_sort(
            want.begin(), want.end(),
            [](const OctreeSortRecord& p, const OctreeSortRecord& q) { return p.key < q.key; });
        simfilter::octree_detail::sort_records(a.data(), b.data(), n, bits, workers);
        for (std::size_t i = 0; i < n; ++i) {
          ASSERT_EQ(b[i].key, want[i].key)
              << "bits " << bits << " skew " << skew << " at " << i << " seed " << seed;
          ASSERT_EQ(b[i].index, want[i].index) << "bits " << bits << " skew " << skew;
          ASSERT_EQ(b[i].x, want[i].x);
        }
      }
}
