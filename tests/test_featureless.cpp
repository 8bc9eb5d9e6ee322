// test_featureless.cpp: feature_share against shapes with and without features, and denoise's
// wider similarity width on a cloud without them (DenoiseParams::featureless_sigma_scale).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "simfilter/cloud.hpp"
#include "simfilter/denoise.hpp"
#include "simfilter/io.hpp"
#include "simfilter/octree.hpp"
#include "support/test_support.hpp"

namespace {

constexpr std::uint32_t kSeed = 20121616;  // fixed: sampling and noise
constexpr std::size_t kPoints = 30000;
constexpr double kNoise = 0.005 * 1.7320508075688772;  // 0.5 % of the unit box's diagonal

// Portable draws: the same numbers with every standard library.
using simfilter_test::gaussian;
using simfilter_test::uniform01;

struct Cloud {
  std::vector<double> x, y, z;
  void add(std::mt19937& g, double a, double b, double c) {
    x.push_back(a + kNoise * gaussian(g));
    y.push_back(b + kNoise * gaussian(g));
    z.push_back(c + kNoise * gaussian(g));
  }
};

// Sphere of radius 0.5 about the origin.
Cloud sphere(std::uint32_t seed) {
  std::mt19937 g(seed);
  Cloud c;
  for (std::size_t i = 0; i < kPoints; ++i) {
    const double u = 2.0 * uniform01(g) - 1.0, t = 6.283185307179586 * uniform01(g);
    const double rho = std::sqrt(1.0 - u * u);
    c.add(g, 0.5 * rho * std::cos(t), 0.5 * rho * std::sin(t), 0.5 * u);
  }
  return c;
}

// The cube [-0.5, 0.5]^3.
Cloud cube(std::uint32_t seed) {
  std::mt19937 g(seed);
  Cloud c;
  for (std::size_t i = 0; i < kPoints; ++i) {
    const int face = static_cast<int>(g() % 6u);
    double p[3] = {uniform01(g) - 0.5, uniform01(g) - 0.5, uniform01(g) - 0.5};
    p[face / 2] = (face % 2 == 0) ? 0.5 : -0.5;
    c.add(g, p[0], p[1], p[2]);
  }
  return c;
}

// The unit square with a step of `step` across x = 0.5 (a shallow feature on a plane).
Cloud stepped_plane(std::uint32_t seed, double step) {
  std::mt19937 g(seed);
  Cloud c;
  for (std::size_t i = 0; i < kPoints; ++i) {
    const double a = uniform01(g), b = uniform01(g);
    c.add(g, a, b, a < 0.5 ? 0.0 : step);
  }
  return c;
}

double share_of(const Cloud& c, double scale = 1.0) {
  std::vector<float> x, y, z;
  for (std::size_t i = 0; i < c.x.size(); ++i) {
    x.push_back(static_cast<float>(scale * c.x[i]));
    y.push_back(static_cast<float>(scale * c.y[i]));
    z.push_back(static_cast<float>(scale * c.z[i]));
  }
  const float r = simfilter::estimate_radius(x.data(), y.data(), z.data(), x.size(), 30);
  simfilter::Octree tree;
  tree.build(x.data(), y.data(), z.data(), x.size(), r, 1);
  return simfilter::feature_share(tree, r);
}

double sphere_rmse(const simfilter::PointCloud& c) {
  double s = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double d = std::hypot(c.absolute(i, 0), c.absolute(i, 1), c.absolute(i, 2)) - 0.5;
    s += d * d;
  }
  return std::sqrt(s / static_cast<double>(c.size()));
}

TEST(FeatureShare, ASphereReadsNoFeaturesAndEdgesAndStepsDo) {
  SCOPED_TRACE("seed " + std::to_string(kSeed));
  const simfilter::DenoiseParams dp;  // featureless_share: the line denoise draws
  const double s = share_of(sphere(kSeed)), c = share_of(cube(kSeed));
  // A step of 4 noise deviations across the middle of a unit square.
  const double st = share_of(stepped_plane(kSeed, 4.0 * kNoise));
  const double flat = share_of(stepped_plane(kSeed, 0.0));
  std::printf("sphere %.4f, cube %.4f, stepped plane %.4f, plane %.4f\n", s, c, st, flat);
  // Measured: sphere 0, cube 0.4398, step 0.0850, plane 0.0004 (the residual's own spread).
  EXPECT_LT(s, dp.featureless_share);
  EXPECT_LT(flat, dp.featureless_share);
  EXPECT_GT(c, 0.2);
  EXPECT_GT(st, 0.04);
}

TEST(FeatureShare, DoesNotDependOnTheUnitsAndNeedsAHundredBalls) {
  SCOPED_TRACE("seed " + std::to_string(kSeed));
  const Cloud c = cube(kSeed);
  // x 1024 is exact in float: the same balls, the same fits relative to the radius.
  EXPECT_NEAR(share_of(c, 1024.0), share_of(c), 1e-12);
  Cloud few;
  few.x.assign(c.x.begin(), c.x.begin() + 60);
  few.y.assign(c.y.begin(), c.y.begin() + 60);
  few.z.assign(c.z.begin(), c.z.begin() + 60);
  EXPECT_EQ(share_of(few), 1.0);  // too few balls to call the cloud smooth
}

TEST(Featureless, WidensTheSimilarityOnASphereAndLeavesTheCubeAlone) {
  SCOPED_TRACE("seed " + std::to_string(kSeed));
  simfilter::DenoiseParams dp;
  dp.backend = simfilter::Backend::Reference;
  const Cloud s = sphere(kSeed), c = cube(kSeed);
  simfilter::PointCloud wide = simfilter::make_cloud(s.x, s.y, s.z), plain = wide;
  const simfilter::DenoiseReport rw = simfilter::denoise(wide, dp);
  simfilter::DenoiseParams off = dp;
  off.featureless_sigma_scale = 0.0;
  const simfilter::DenoiseReport ro = simfilter::denoise(plain, off);
  const double a = sphere_rmse(wide), b = sphere_rmse(plain);
  std::printf("sphere: featureless %.6f (share %.4f, sigma %.3g), off %.6f (sigma %.3g)\n", a,
              rw.feature_share, rw.sigma, b, ro.sigma);
  EXPECT_LT(rw.feature_share, dp.featureless_share);
  EXPECT_LT(ro.feature_share, 0.0);  // off: not read
  // The last pass's factor goes from 1 to 2.5; the heights it scales are those of the first
  // pass's output, so the widths differ by about that.
  EXPECT_GT(rw.sigma, 2.0 * ro.sigma);
  // Measured 0.947 here (0.593 against 0.626 x 1e-3); 0.897 on the bench's 100k sphere
  // (bench/quality, featureless: 0.853 -> 0.765, the swept floor 0.751).
  EXPECT_LT(a, 0.98 * b);
  // The cube has edges: the test reads them and the output is the same to the bit.
  simfilter::PointCloud cw = simfilter::make_cloud(c.x, c.y, c.z), co = cw;
  const simfilter::DenoiseReport rc = simfilter::denoise(cw, dp);
  simfilter::denoise(co, off);
  EXPECT_GT(rc.feature_share, 0.2);
  for (std::size_t i = 0; i < cw.size(); ++i)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(cw.absolute(i, k), co.absolute(i, k)) << "point " << i;
  // A given sigma: nothing automatic to widen, nothing read.
  simfilter::DenoiseParams given = dp;
  given.sigma = 0.01;
  given.passes = 1;
  simfilter::PointCloud g = simfilter::make_cloud(s.x, s.y, s.z);
  EXPECT_LT(simfilter::denoise(g, given).feature_share, 0.0);
}

TEST(Featureless, CliReportsTheShareAndRejectsABadOne) {
  const Cloud s = sphere(kSeed);
  const std::string in = simfilter_test::tmp("featureless_sphere.ply");
  const std::string out = simfilter_test::tmp("featureless_sphere_out.ply");
  simfilter::write_cloud(in, simfilter::make_cloud(s.x, s.y, s.z));
  std::string text;
  ASSERT_EQ(simfilter_test::run_cli("--json info '" + in + "'", &text), 0) << text;
  const double info = simfilter_test::json_number(text, "feature_share");
  EXPECT_LT(info, 0.005) << text;
  ASSERT_EQ(
      simfilter_test::run_cli(
          "--json denoise '" + in + "' -o '" + out + "' --backend reference --passes 1", &text),
      0)
      << text;
  EXPECT_EQ(simfilter_test::json_number(text, "feature_share"), info) << text;
  std::remove(out.c_str());
  EXPECT_NE(
      simfilter_test::run_cli(
          "denoise '" + in + "' -o '" + out + "' --backend reference --featureless-share 2", &text),
      0);
  EXPECT_NE(text.find("featureless-share must be in [0, 1]"), std::string::npos) << text;
  std::FILE* f = std::fopen(out.c_str(), "rb");
  EXPECT_EQ(f, nullptr) << "no output on bad parameters";
  if (f) std::fclose(f);
}

}  // namespace
