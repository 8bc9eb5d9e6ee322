// test_quality_guard.cpp: CI guard that default denoise beats the bilateral baseline on a noisy
// cube.
//
// The margins come from bench/quality/RESULTS.md ("CI guard"): on a 30k-point cube with noise
// 0.5% of the bbox diagonal (k = 30), default denoise (sigma scale 0.325, last pass 1)
// measured 0.661 (surface) and 0.553 (edge) of our bilateral at its best setting there; this
// test's own sampling of the same cube measures 0.638 and 0.530. The bounds leave about 1.5%
// and 5% (of the bench's ratio) of slack.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

#include "simfilter/cloud.hpp"
#include "simfilter/denoise.hpp"

namespace {

constexpr std::uint32_t kSeed = 20120616;  // fixed: sampling and noise
constexpr std::size_t kPoints = 30000;
constexpr double kHalf = 0.5;         // unit cube [-0.5, 0.5]^3
constexpr double kNoiseFrac = 0.005;  // of the bounding-box diagonal, per coordinate
constexpr double kEdgeBand = 0.02;    // edge points: within 2% of the side from an edge
// Bilateral at its best setting on the bench's 30k cube (2 iterations, automatic sigma_n x 2).
constexpr int kBilateralIterations = 2;
constexpr double kBilateralSigmaNScale = 2.0;
// Measured ratios (denoise / bilateral) plus slack; see RESULTS.md.
constexpr double kMaxSurfaceRatio = 0.67;
constexpr double kMaxEdgeRatio = 0.58;

// Uniform in [0, 1) from the 32-bit Mersenne twister, whose output sequence the standard fixes
// (std::uniform_real_distribution and std::normal_distribution are not portable).
double uniform01(std::mt19937& g) {
  return (g() + 0.5) / 4294967296.0;
}

double gaussian(std::mt19937& g) {
  const double u1 = uniform01(g), u2 = uniform01(g);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

struct NoisyCube {
  std::vector<double> x, y, z;  // noisy
  std::vector<bool> near_edge;  // of the clean sample
};

NoisyCube make_noisy_cube() {
  std::mt19937 g(kSeed);
  NoisyCube c;
  const double sd = kNoiseFrac * std::sqrt(3.0);
  for (std::size_t i = 0; i < kPoints; ++i) {
    const int face = static_cast<int>(g() % 6u);
    double p[3] = {uniform01(g) - kHalf, uniform01(g) - kHalf, uniform01(g) - kHalf};
    p[face / 2] = (face % 2 == 0) ? kHalf : -kHalf;
    double edge = 1e9;
    for (int ax = 0; ax < 3; ++ax) {
      const double a = std::fabs(p[(ax + 1) % 3]) - kHalf, b = std::fabs(p[(ax + 2) % 3]) - kHalf;
      edge = std::min(edge, std::hypot(a, b));
    }
    c.near_edge.push_back(edge <= kEdgeBand);
    c.x.push_back(p[0] + sd * gaussian(g));
    c.y.push_back(p[1] + sd * gaussian(g));
    c.z.push_back(p[2] + sd * gaussian(g));
  }
  return c;
}

// Exact unsigned distance to the cube's surface.
double cube_distance(double x, double y, double z) {
  const double q[3] = {std::fabs(x) - kHalf, std::fabs(y) - kHalf, std::fabs(z) - kHalf};
  double out = 0.0, in = -1e9;
  for (double v : q) {
    out += std::max(v, 0.0) * std::max(v, 0.0);
    in = std::max(in, v);
  }
  return std::fabs(std::sqrt(out) + std::min(in, 0.0));
}

struct Rmse {
  double surface = 0.0, edge = 0.0;
};

Rmse measure(const simfilter::PointCloud& cloud, const NoisyCube& c) {
  double s = 0.0, e = 0.0;
  std::size_t ne = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double d =
        cube_distance(cloud.absolute(i, 0), cloud.absolute(i, 1), cloud.absolute(i, 2));
    s += d * d;
    if (c.near_edge[i]) {
      e += d * d;
      ++ne;
    }
  }
  return {std::sqrt(s / static_cast<double>(cloud.size())), std::sqrt(e / static_cast<double>(ne))};
}

TEST(QualityGuard, DefaultDenoiseBeatsBilateralOnNoisyCube) {
  SCOPED_TRACE("seed " + std::to_string(kSeed) + ", " + std::to_string(kPoints) + " points");
  const NoisyCube c = make_noisy_cube();
  const simfilter::PointCloud noisy = simfilter::make_cloud(c.x, c.y, c.z);
  const Rmse before = measure(noisy, c);

  simfilter::PointCloud ours = noisy;
  simfilter::DenoiseParams dp;  // defaults, automatic radius and sigma
  dp.backend = simfilter::Backend::Reference;
  const simfilter::DenoiseReport rep = simfilter::denoise(ours, dp);
  ASSERT_EQ(ours.size(), kPoints);
  ASSERT_GT(rep.radius, 0.0);

  simfilter::PointCloud bil = noisy;
  simfilter::BilateralParams bp;
  bp.radius = rep.radius;  // the same radius for both, as the paper compares them
  bp.iterations = kBilateralIterations;
  bp.sigma_n_scale = kBilateralSigmaNScale;
  bp.backend = simfilter::Backend::Reference;
  simfilter::bilateral(bil, bp);

  const Rmse a = measure(ours, c), b = measure(bil, c);
  const std::string msg = "noisy " + std::to_string(before.surface) + " / " +
                          std::to_string(before.edge) + ", denoise " + std::to_string(a.surface) +
                          " / " + std::to_string(a.edge) + ", bilateral " +
                          std::to_string(b.surface) + " / " + std::to_string(b.edge) +
                          " (surface / edge RMSE), radius " + std::to_string(rep.radius);
  std::printf("%s\n", msg.c_str());
  // Both filters must actually remove noise, or the ratio says nothing.
  EXPECT_LT(b.surface, 0.6 * before.surface) << msg;
  EXPECT_LT(a.surface, kMaxSurfaceRatio * b.surface) << msg;
  EXPECT_LT(a.edge, kMaxEdgeRatio * b.edge) << msg;
  // Dense and noisy: MCM removes noise in every step, the early stop must not end it.
  EXPECT_EQ(rep.mcm_steps, std::vector<int>(static_cast<std::size_t>(dp.passes), dp.mcm_iterations))
      << msg;
}

// The sparse regime of the PU-Net 5k set (bench/quality/RESULTS.md): a sphere of kSparsePoints
// points, noise 1% of its radius, k = 30. The ball is then large against the curvature and MCM
// turns from removing noise to shrinking the sphere after a step or two.
constexpr std::size_t kSparsePoints = 3000;
constexpr double kSparseNoise = 0.01;  // of the radius, per coordinate
// Measured here: noisy 9.94e-3; default denoise (MCM stops after 1 step, so every pass uses
// the bilateral base) 2.123e-3; the MCM base with the early stop 1.848e-3 (1 step kept); the
// MCM base without it 2.343e-3; our bilateral, better of 2 and 3 iterations, 9.116e-3.
// Bounds: the measured ratios plus slack.
constexpr double kMaxSparseRatio = 0.3;    // default / bilateral (measured 0.233)
constexpr double kMaxDefaultRatio = 0.95;  // default / MCM without the stop (measured 0.938)
constexpr double kMaxStopRatio = 0.85;     // MCM with the stop / without (measured 0.789)

TEST(QualityGuard, DefaultDenoiseBeatsBilateralOnSparseSphere) {
  SCOPED_TRACE("seed " + std::to_string(kSeed) + ", " + std::to_string(kSparsePoints) + " points");
  std::mt19937 g(kSeed);
  std::vector<double> x, y, z;
  for (std::size_t i = 0; i < kSparsePoints; ++i) {  // uniform on the unit sphere, plus noise
    const double u = 2.0 * uniform01(g) - 1.0, t = 6.283185307179586 * uniform01(g);
    const double rho = std::sqrt(1.0 - u * u);
    x.push_back(rho * std::cos(t) + kSparseNoise * gaussian(g));
    y.push_back(rho * std::sin(t) + kSparseNoise * gaussian(g));
    z.push_back(u + kSparseNoise * gaussian(g));
  }
  const simfilter::PointCloud noisy = simfilter::make_cloud(x, y, z);
  auto rmse = [](const simfilter::PointCloud& c) {
    double s = 0.0;
    for (std::size_t i = 0; i < c.size(); ++i) {
      const double d = std::hypot(c.absolute(i, 0), c.absolute(i, 1), c.absolute(i, 2)) - 1.0;
      s += d * d;
    }
    return std::sqrt(s / static_cast<double>(c.size()));
  };
  simfilter::PointCloud ours = noisy;
  simfilter::DenoiseParams dp;
  dp.backend = simfilter::Backend::Reference;
  const simfilter::DenoiseReport rep = simfilter::denoise(ours, dp);
  ASSERT_FALSE(rep.mcm_steps.empty());
  double best_bil = 1e9;
  for (int it : {2, 3}) {  // the bilateral at its better iteration count, as in the bench
    simfilter::PointCloud bil = noisy;
    simfilter::BilateralParams bp;
    bp.radius = rep.radius;
    bp.iterations = it;
    bp.backend = simfilter::Backend::Reference;
    simfilter::bilateral(bil, bp);
    best_bil = std::min(best_bil, rmse(bil));
  }
  simfilter::PointCloud mcm = noisy, plain = noisy;  // MCM base with and without the stop
  dp.base = simfilter::SmoothBase::Mcm;
  const simfilter::DenoiseReport rm = simfilter::denoise(mcm, dp);
  dp.mcm_stop = 0.0;
  simfilter::denoise(plain, dp);
  const double a = rmse(ours), n = rmse(noisy), m = rmse(mcm), p = rmse(plain);
  const std::string msg = "noisy " + std::to_string(n) + ", denoise " + std::to_string(a) +
                          " (MCM steps " + std::to_string(rep.mcm_steps[0]) + "), MCM base " +
                          std::to_string(m) + " (steps " + std::to_string(rm.mcm_steps[0]) +
                          "), without the stop " + std::to_string(p) + ", bilateral " +
                          std::to_string(best_bil) + ", radius " + std::to_string(rep.radius);
  std::printf("%s\n", msg.c_str());
  EXPECT_EQ(rep.mcm_steps[0], 0) << msg;  // switched to the bilateral base
  EXPECT_LT(rm.mcm_steps[0], dp.mcm_iterations) << msg;
  EXPECT_LT(a, kMaxSparseRatio * best_bil) << msg;
  EXPECT_LT(a, kMaxDefaultRatio * p) << msg;
  EXPECT_LT(m, kMaxStopRatio * p) << msg;
}

}  // namespace
