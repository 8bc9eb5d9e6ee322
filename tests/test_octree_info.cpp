// test_octree_info.cpp: `simfilter info` reports the automatic radius and the octree built for it.
#include <gtest/gtest.h>

#include <cstdlib>
#include <random>
#include <simfilter/io.hpp>
#include <simfilter/octree.hpp>
#include <string>

#include "support/test_support.hpp"

namespace {

// The number after "key": in a flat JSON object.
double json_number(const std::string& json, const std::string& key) {
  const std::string tag = "\"" + key + "\":";
  const std::size_t at = json.find(tag);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + tag.size(), nullptr);
}

}  // namespace

TEST(OctreeInfo, ReportsRadiusLevelCellsAndLargestCell) {
  // A noisy sphere written to a temporary PLY file (fixed seed).
  const std::uint32_t seed = 909;
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> x, y, z;
  for (int i = 0; i < 20000; ++i) {
    double p[3] = {g(rng), g(rng), g(rng)};
    const double len = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) + 1e-12;
    x.push_back(100.0 + p[0] / len + 0.002 * g(rng));
    y.push_back(p[1] / len + 0.002 * g(rng));
    z.push_back(p[2] / len + 0.002 * g(rng));
  }
  const std::string path = simfilter_test::temp_dir() + "/sphere.ply";
  simfilter::write_cloud(path, simfilter::make_cloud(x, y, z));

  std::string out;
  ASSERT_EQ(simfilter_test::run_cli("--json info " + path, &out), 0) << out;
  const simfilter::PointCloud c = simfilter::read_cloud(path);
  const float r = simfilter::estimate_radius(c.x.data(), c.y.data(), c.z.data(), c.size(), 30);
  simfilter::Octree oct;
  oct.build(c.x.data(), c.y.data(), c.z.data(), c.size(), r);
  std::uint32_t largest = 0;
  for (std::uint32_t n : oct.cell_count()) largest = std::max(largest, n);
  SCOPED_TRACE("seed " + std::to_string(seed) + ": " + out);
  EXPECT_GT(r, 0.f);
  EXPECT_NEAR(json_number(out, "radius_k30"), r, 1e-6 * r);
  EXPECT_EQ(json_number(out, "octree_level"), oct.grid().level);
  EXPECT_EQ(json_number(out, "octree_cells"), static_cast<double>(oct.num_cells()));
  EXPECT_EQ(json_number(out, "octree_largest_cell"), static_cast<double>(largest));

  ASSERT_EQ(simfilter_test::run_cli("info " + path, &out), 0) << out;
  EXPECT_NE(out.find("radius (k = 30, estimated)"), std::string::npos) << out;
  EXPECT_NE(out.find("octree level"), std::string::npos) << out;
}

TEST(OctreeInfo, SparseBallShareCountsThePointsTheRadiusLeavesAlone) {
  // A dense patch (60 x 60 at spacing 0.01) and 600 points at spacing 1 beside it: at the
  // patch's radius each far point's ball holds only itself. Under 5,000 points every one is
  // read, so the share is exactly 600 / 4,200; the patch alone reads 0; a radius of 2.5
  // reaches every far point's neighbours (spacing 1), so none is sparse.
  const std::uint32_t seed = 20261222;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.001);
  std::vector<double> x, y, z;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      x.push_back(0.01 * i);
      y.push_back(0.01 * j);
      z.push_back(noise(rng));
    }
  const simfilter::PointCloud patch = simfilter::make_cloud(x, y, z);
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 20; ++j) {
      x.push_back(10.0 + i);
      y.push_back(j);
      z.push_back(noise(rng));
    }
  const simfilter::PointCloud mixed = simfilter::make_cloud(x, y, z);
  SCOPED_TRACE("seed " + std::to_string(seed));
  auto share = [](const simfilter::PointCloud& c, float r) {
    simfilter::Octree oct;
    oct.build(c.x.data(), c.y.data(), c.z.data(), c.size(), r);
    return simfilter::sparse_ball_share(oct, r);
  };
  const float r =
      simfilter::estimate_radius(mixed.x.data(), mixed.y.data(), mixed.z.data(), mixed.size(), 30);
  ASSERT_LT(r, 0.5f);  // set by the patch
  EXPECT_DOUBLE_EQ(share(mixed, r), 600.0 / 4200.0);
  EXPECT_EQ(share(patch, r), 0.0);
  EXPECT_EQ(share(mixed, 2.5f), 0.0);
  // The same reading in `info`.
  const std::string path = simfilter_test::temp_dir() + "/mixed.ply";
  simfilter::write_cloud(path, mixed);
  std::string out;
  ASSERT_EQ(simfilter_test::run_cli("--json info " + path, &out), 0) << out;
  EXPECT_NEAR(json_number(out, "sparse_balls"), 600.0 / 4200.0, 1e-12) << out;
}
