// test_noise_estimate.cpp: estimate_noise (quadric fits) against known noise, its use as the
// bilateral base's width, and `simfilter info`'s report of it.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "simfilter/cloud.hpp"
#include "simfilter/denoise.hpp"
#include "simfilter/io.hpp"
#include "simfilter/octree.hpp"
#include "support/test_support.hpp"

namespace {

using simfilter::estimate_noise;
using simfilter::Octree;

struct Points {
  std::vector<float> x, y, z;
  void add(double a, double b, double c) {
    x.push_back(static_cast<float>(a));
    y.push_back(static_cast<float>(b));
    z.push_back(static_cast<float>(c));
  }
};

// n points uniform on the unit square z = 0, Gaussian noise sigma on every coordinate.
Points noisy_plane(std::size_t n, double sigma, unsigned seed) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> e(0.0, sigma);
  Points p;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = u(g), b = u(g);
    p.add(a + e(g), b + e(g), e(g));
  }
  return p;
}

// n points uniform on the unit sphere, Gaussian noise sigma on every coordinate.
Points noisy_sphere(std::size_t n, double sigma, unsigned seed) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> e(0.0, sigma);
  Points p;
  for (std::size_t i = 0; i < n; ++i) {
    const double c = u(g), t = 3.141592653589793 * u(g), s = std::sqrt(1.0 - c * c);
    p.add(s * std::cos(t) + e(g), s * std::sin(t) + e(g), c + e(g));
  }
  return p;
}

double estimate(const Points& p, float radius) {
  Octree tree;
  tree.build(p.x.data(), p.y.data(), p.z.data(), p.x.size(), radius, 1);
  return estimate_noise(tree, radius);
}

// The table comes from other draws of the same plane (bench/quality/noise_estimators.py
// plane-quadric, 20,000 points): the median over 20,000 fits varies by about 1 % between draws.
constexpr double kPlaneTolerance = 0.04;

TEST(NoiseEstimate, ReadsTheNoiseOfAPlaneFromSmallToComparableWithTheSpacing) {
  // 20,000 points on the unit square: the 16th neighbour is at about 0.016. At sigma 0.0005 the
  // raw residual reads 0.96 of the noise; at 0.006 (sigma / rho16 0.35) 0.80 and at 0.01 0.62,
  // which the table brings back to 1.
  for (const double sigma : {0.0005, 0.002, 0.006, 0.01}) {
    const unsigned seed = 4100u + static_cast<unsigned>(sigma * 1e4);
    const double est = estimate(noisy_plane(20000, sigma, seed), 0.02f);
    EXPECT_NEAR(est / sigma, 1.0, kPlaneTolerance) << "sigma " << sigma << ", seed " << seed;
  }
}

TEST(NoiseEstimate, CurvatureDoesNotReadAsNoise) {
  // A sphere whose 16 nearest span 0.1 of its radius: a plane fit's residual would carry the
  // sagitta; the quadric fit follows it. Noise-free, the estimate is a small fraction of the
  // spacing; noisy, it reads the noise.
  const unsigned seed = 4200;
  const double clean = estimate(noisy_sphere(20000, 0.0, seed), 0.04f);
  EXPECT_LT(clean, 1e-4) << "seed " << seed;  // measured 9e-8; the 16th neighbour is at 0.057
  const double sigma = 0.004;
  const double est = estimate(noisy_sphere(20000, sigma, seed), 0.04f);
  EXPECT_NEAR(est / sigma, 1.0, kPlaneTolerance) << "seed " << seed;
}

TEST(NoiseEstimate, ScalesWithTheCloudAndNeedsSixteenPoints) {
  const unsigned seed = 4300;
  Points p = noisy_plane(5000, 0.003, seed);
  const double est = estimate(p, 0.03f);
  for (auto* v : {&p.x, &p.y, &p.z})
    for (float& c : *v) c *= 8.f;  // exact in float: the same neighbours, every offset x 8
  EXPECT_NEAR(estimate(p, 0.24f) / est, 8.0, 8.0 * 1e-9) << "seed " << seed;
  for (auto* v : {&p.x, &p.y, &p.z})
    for (float& c : *v) c *= 1.f / 8192.f;  // units of 1e-4: the fit's ridge stays relative
  EXPECT_NEAR(estimate(p, 0.24f / 8192.f) / est, 1.0 / 1024.0, 1e-9 / 1024.0) << "seed " << seed;
  Points few = noisy_plane(15, 0.003, seed);
  EXPECT_EQ(estimate(few, 0.5f), 0.0);
}

TEST(NoiseEstimate, IsTheBilateralBaseWidthUnlessOneIsGiven) {
  // The first pass's sigma_n on the bilateral base is base_sigma_n_scale x the estimate of the
  // input; a given base_sigma_n replaces it; the MCM base reports none.
  const std::uint64_t seed = 4400;
  std::vector<double> x, y, z;
  simfilter_test::noisy_cube(6000, 0.01, seed, x, y, z);
  simfilter::DenoiseParams p;
  p.backend = simfilter::Backend::Reference;
  p.base = simfilter::SmoothBase::Bilateral;
  p.passes = 1;
  simfilter::PointCloud c = simfilter::make_cloud(x, y, z);
  const simfilter::DenoiseReport rep = simfilter::denoise(c, p);
  Points pts;
  for (std::size_t i = 0; i < x.size(); ++i) pts.add(x[i], y[i], z[i]);  // the cube is centred
  const double est = estimate(pts, static_cast<float>(rep.radius));
  ASSERT_GT(est, 0.0);
  // The pipeline's octree has another cell edge and its float positions are relative to the
  // bounding-box centre (here within float rounding of the origin): the same fits, summed in
  // another order.
  EXPECT_NEAR(rep.base_sigma_n / (p.base_sigma_n_scale * est), 1.0, 1e-5) << "seed " << seed;
  // The cube's faces are planes: the estimate reads the noise, plus what the fits across its
  // edges and corners add (measured 1.08).
  EXPECT_NEAR(est / 0.01, 1.0, 0.15) << "seed " << seed;
  p.base_sigma_n = 0.02;
  c = simfilter::make_cloud(x, y, z);
  EXPECT_EQ(simfilter::denoise(c, p).base_sigma_n, 0.02) << "seed " << seed;
  p.base = simfilter::SmoothBase::Mcm;
  c = simfilter::make_cloud(x, y, z);
  EXPECT_EQ(simfilter::denoise(c, p).base_sigma_n, 0.0) << "seed " << seed;
}

TEST(NoiseEstimate, TheSampledReadingsAreTheSameOnAnyThreadCount) {
  // The three readings of the base choice share out their sampled balls among workers; each
  // ball is read alone, so the thread count must not move a bit of any of them.
  const unsigned seed = 4600;
  const Points p = noisy_sphere(60000, 0.01, seed);
  const float radius = 0.05f;
  Octree tree;
  tree.build(p.x.data(), p.y.data(), p.z.data(), p.x.size(), radius, 1);
  const double noise = estimate_noise(tree, radius, 1);
  const double share = simfilter::feature_share(tree, radius, 1);
  const simfilter::ThinWalls walls = simfilter::detect_thin_walls(tree, radius, 1);
  ASSERT_GT(noise, 0.0) << "seed " << seed;
  ASSERT_GT(walls.balls, 1000u) << "seed " << seed;
  ASSERT_GT(walls.fraction, 0.0) << "seed " << seed << ": some balls split, so the gaps count";
  for (const int threads : {2, 3, 7, 0}) {
    EXPECT_EQ(estimate_noise(tree, radius, threads), noise) << threads << " threads, seed " << seed;
    EXPECT_EQ(simfilter::feature_share(tree, radius, threads), share) << threads << " threads";
    const simfilter::ThinWalls w = simfilter::detect_thin_walls(tree, radius, threads);
    EXPECT_EQ(w.balls, walls.balls) << threads << " threads, seed " << seed;
    EXPECT_EQ(w.fraction, walls.fraction) << threads << " threads, seed " << seed;
    EXPECT_EQ(w.gap, walls.gap) << threads << " threads, seed " << seed;
  }
}

TEST(NoiseEstimate, InfoReportsIt) {
  // `simfilter info` builds the octree at the k = 30 radius and reports the estimate, what a
  // user would pass a multiple of as --base-sigma-n.
  const unsigned seed = 4500;
  const double sigma = 0.004;
  const Points p = noisy_plane(20000, sigma, seed);
  std::vector<double> x(p.x.begin(), p.x.end()), y(p.y.begin(), p.y.end()),
      z(p.z.begin(), p.z.end());
  const std::string path = simfilter_test::tmp("plane.ply");
  simfilter::write_cloud(path, simfilter::make_cloud(x, y, z));
  std::string text;
  ASSERT_EQ(simfilter_test::run_cli("--json info '" + path + "'", &text), 0) << text;
  const std::size_t at = text.find("\"noise\":");
  ASSERT_NE(at, std::string::npos) << text;
  const double noise = std::stod(text.substr(at + 8));
  EXPECT_NEAR(noise / sigma, 1.0, kPlaneTolerance) << "seed " << seed << ": " << text;
}

}  // namespace
