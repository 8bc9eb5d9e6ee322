// test_quality_guard.cpp: CI guards: default denoise beats the bilateral (cube, sphere, PU-Net)
// and leaves an MCM base that pulls thin parts together (PU-Net chair).
//
// The margins come from bench/quality/RESULTS.md ("CI guard"): on a 30k-point cube with noise
// 0.5% of the bbox diagonal (k = 30), default denoise (sigma scale 0.35, last pass 1, isolated
// points reached) measured 0.648 (surface) and 0.527 (edge) of our bilateral at its best
// setting there; this test's own sampling of the same cube measures 0.629 and 0.536. The
// bounds leave about 3% and 6% (of the bench's ratio) of slack.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include "simfilter/cloud.hpp"
#include "simfilter/denoise.hpp"
#include "support/test_support.hpp"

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
constexpr double kMaxEdgeRatio = 0.56;

// Portable draws: the same numbers with every standard library.
using simfilter_test::gaussian;
using simfilter_test::uniform01;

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
  return simfilter_test::cube_surface_distance(x, y, z, kHalf);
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
  // Nor must the collapse check fire: its MCM base moved the points as noise does (bench:
  // 0.77 x the noise estimate on the 100k cube at 0.5 %).
  EXPECT_EQ(rep.base, "mcm") << msg;
  EXPECT_EQ(rep.base_reason, "MCM kept") << msg;
  EXPECT_GT(rep.mcm_collapse_reading, 0.5) << msg;
  EXPECT_LT(rep.mcm_collapse_reading, dp.mcm_collapse) << msg;
  // Nor the output check: the first pass moved the points as far as noise does (bench: 0.65).
  EXPECT_GT(rep.output_collapse_reading, 0.5) << msg;
  EXPECT_LT(rep.output_collapse_reading, dp.output_collapse) << msg;
}

// The sparse regime of the PU-Net 5k set (bench/quality/RESULTS.md): a sphere of kSparsePoints
// points, noise 1% of its radius, k = 30. The ball is then large against the curvature and MCM
// turns from removing noise to shrinking the sphere after a step or two.
constexpr std::size_t kSparsePoints = 3000;
constexpr double kSparseNoise = 0.01;  // of the radius, per coordinate
// Measured here: noisy 9.94e-3; default denoise (MCM stops after 1 step, so every pass uses
// the bilateral base; the sphere reads featureless, so the similarity is wide) 2.243e-3; the
// MCM base with the early stop 1.819e-3 (1 step kept); the MCM base without it 2.345e-3; our
// bilateral, better of 2 and 3 iterations, 9.116e-3. (Before featureless_sigma_scale: 2.257,
// 1.848 and 2.343e-3.)
// Bounds: the measured ratios plus slack.
constexpr double kMaxSparseRatio = 0.3;    // default / bilateral (measured 0.246)
constexpr double kMaxDefaultRatio = 0.99;  // default / MCM without the stop (measured 0.956)
constexpr double kMaxStopRatio = 0.85;     // MCM with the stop / without (measured 0.776)

// The bilateral's error at its better iteration count (2 or 3), as the bench takes it.
template <class Rmse>
double best_bilateral(const simfilter::PointCloud& noisy, double radius, const Rmse& rmse) {
  double best = 1e300;
  for (int it : {2, 3}) {
    simfilter::PointCloud bil = noisy;
    simfilter::BilateralParams bp;
    bp.radius = radius;
    bp.iterations = it;
    bp.backend = simfilter::Backend::Reference;
    simfilter::bilateral(bil, bp);
    best = std::min(best, rmse(bil));
  }
  return best;
}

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
  const double best_bil = best_bilateral(noisy, rep.radius, rmse);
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
  EXPECT_EQ(rep.base, "bilateral") << msg;
  EXPECT_EQ(rep.base_reason, "MCM stopped early") << msg;
  EXPECT_LT(rm.mcm_steps[0], dp.mcm_iterations) << msg;
  EXPECT_EQ(rm.base, "mcm") << msg;  // asked for: kept though it stopped
  EXPECT_EQ(rm.base_reason, "requested") << msg;
  EXPECT_LT(a, kMaxSparseRatio * best_bil) << msg;
  EXPECT_LT(a, kMaxDefaultRatio * p) << msg;
  EXPECT_LT(m, kMaxStopRatio * p) << msg;
}

// The dense regime: a sphere of radius 0.5, kDensePoints points, noise 1 % and 2 % of the
// bbox diagonal, k = 30. MCM's steps there decay slowly (1 %: 0.11 of the first step by the
// eighth) or hardly at all (2 %: the noise fills the ball, the input's noise estimate reads 0.66
// of the radius), yet every step still lowers the error: the early stop must not fire, and the
// MCM base must stay (bench/quality/RESULTS.md, "The early stop on dense clouds").
constexpr std::size_t kDensePoints = 30000;
struct DenseCase {
  double noise;      // of the bbox diagonal, per coordinate
  double max_ratio;  // default / base bilateral: this test's measure plus slack
  bool noisy_ball;   // the noise estimate reads above kNoisyBall (0.55) x the radius
};

// Named in test listings by its noise, not its bytes.
void PrintTo(const DenseCase& c, std::ostream* os) {
  *os << "noise " << c.noise << ", bound " << c.max_ratio;
}

class DenseSphere : public ::testing::TestWithParam<DenseCase> {};

TEST_P(DenseSphere, KeepsEveryMcmStepWhereTheyStillRemoveNoise) {
  const DenseCase dc = GetParam();
  SCOPED_TRACE("seed " + std::to_string(kSeed) + ", noise " + std::to_string(dc.noise));
  std::mt19937 g(kSeed);
  const double sd = dc.noise * std::sqrt(3.0), r = 0.5;
  std::vector<double> x, y, z;
  for (std::size_t i = 0; i < kDensePoints; ++i) {
    const double u = 2.0 * uniform01(g) - 1.0, t = 6.283185307179586 * uniform01(g);
    const double rho = std::sqrt(1.0 - u * u);
    x.push_back(r * rho * std::cos(t) + sd * gaussian(g));
    y.push_back(r * rho * std::sin(t) + sd * gaussian(g));
    z.push_back(r * u + sd * gaussian(g));
  }
  const simfilter::PointCloud noisy = simfilter::make_cloud(x, y, z);
  auto rmse = [r](const simfilter::PointCloud& c) {
    double s = 0.0;
    for (std::size_t i = 0; i < c.size(); ++i) {
      const double d = std::hypot(c.absolute(i, 0), c.absolute(i, 1), c.absolute(i, 2)) - r;
      s += d * d;
    }
    return std::sqrt(s / static_cast<double>(c.size()));
  };
  simfilter::DenoiseParams dp;
  dp.backend = simfilter::Backend::Reference;
  // The stop rule alone: the sphere's wider featureless width (test_featureless.cpp) would
  // lower both runs (1 %: 1.910 and 8.745e-3).
  dp.featureless_sigma_scale = 0.0;
  simfilter::PointCloud ours = noisy, bil = noisy;
  const simfilter::DenoiseReport rep = simfilter::denoise(ours, dp);
  dp.base = simfilter::SmoothBase::Bilateral;
  simfilter::denoise(bil, dp);
  const double a = rmse(ours), b = rmse(bil);
  const double reading = rep.noise / rep.radius;
  const std::string msg = "noisy " + std::to_string(rmse(noisy)) + ", denoise " +
                          std::to_string(a) + " (base " + rep.base + ", " + rep.base_reason +
                          "), bilateral base " + std::to_string(b) + ", noise / radius " +
                          std::to_string(reading);
  std::printf("%s\n", msg.c_str());
  ASSERT_FALSE(rep.mcm_steps.empty());
  EXPECT_EQ(rep.mcm_steps[0], dp.mcm_iterations) << msg;
  EXPECT_EQ(rep.base, "mcm") << msg;
  EXPECT_EQ(rep.base_reason, "MCM kept") << msg;
  EXPECT_EQ(reading > 0.55, dc.noisy_ball) << msg;  // which of the two rules kept MCM
  EXPECT_LT(a, dc.max_ratio * b) << msg;
}

INSTANTIATE_TEST_SUITE_P(Noise, DenseSphere,
                         // Measured by this test: 1 % 2.150e-3 / 8.983e-3 (0.239), reading 0.46;
                         // 2 % 17.26e-3 / 29.55e-3 (0.584), reading 0.66 (the bilateral base
                         // runs its extra pass, noisy_extra_pass; 10.47e-3 / 30.15e-3 before it).
                         // Before the floor of 0.18 and the noisy-ball rule MCM stopped in both
                         // and took the bilateral base (ratio 1). Bounds: the ratios plus slack.
                         ::testing::Values(DenseCase{0.01, 0.26, false},
                                           DenseCase{0.02, 0.62, true}),
                         [](const ::testing::TestParamInfo<DenseCase>& i) {
                           return std::to_string(static_cast<int>(i.param.noise * 100 + 0.5)) +
                                  "pct";
                         });

// PU-Net 5k shapes at 3 % noise (of the bounding-sphere radius), where MCM stops and the
// bilateral base runs: its width from the quadric-fit estimate (the default) against the width
// the library took before, 2 x 1.4826 x the median displacement of one MCM step. The bench's
// figures (bench/quality/RESULTS.md, punet-quad; numpy noise): default / bilateral star 0.665,
// eight 0.821, duck 0.771, against 0.807, 0.956, 0.843 with the MCM width.
struct PunetCase {
  const char* name;
  double max_default_ratio;  // default / bilateral: the test's own measure plus slack
  double max_gain_ratio;     // default / the MCM-width run: the test's own measure plus slack
};

// Point-to-surface distance of q to a clean cloud with normals (the bench's real-shape metric):
// to the tangent plane of the nearest clean point, or to that point if nearer.
double surface_rmse(const simfilter::PointCloud& out, const std::vector<double>& clean,
                    const std::vector<double>& normal) {
  const std::size_t m = clean.size() / 3;
  double s = 0.0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double q[3] = {out.absolute(i, 0), out.absolute(i, 1), out.absolute(i, 2)};
    std::size_t best = 0;
    double best_d2 = 1e300;
    for (std::size_t j = 0; j < m; ++j) {  // brute force: 5k x 5k
      double d2 = 0.0;
      for (int a = 0; a < 3; ++a) d2 += (q[a] - clean[3 * j + a]) * (q[a] - clean[3 * j + a]);
      if (d2 < best_d2) best_d2 = d2, best = j;
    }
    double h = 0.0;
    for (int a = 0; a < 3; ++a) h += (q[a] - clean[3 * best + a]) * normal[3 * best + a];
    const double d = std::min(std::fabs(h), std::sqrt(best_d2));
    s += d * d;
  }
  return std::sqrt(s / static_cast<double>(out.size()));
}

// A clean PU-Net shape (points and unit normals) with Gaussian noise of `frac` x its
// bounding-sphere radius, seeded by kSeed + its point count. False if the file is missing.
struct PunetCell {
  std::vector<double> clean, normal, x, y, z;
  double sd = 0.0;
  std::uint32_t seed = 0;
};

bool load_punet(const std::string& name, double frac, PunetCell& c) {
  const std::string rel = "punet-mc5k/" + name + ".xyz";
  if (!simfilter_test::has_data(rel)) return false;
  std::ifstream in(simfilter_test::data_file(rel));
  double v[6];
  while (in >> v[0] >> v[1] >> v[2] >> v[3] >> v[4] >> v[5]) {
    const double len = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5]);
    c.clean.insert(c.clean.end(), v, v + 3);
    for (int a = 3; a < 6; ++a) c.normal.push_back(v[a] / len);
  }
  const std::size_t n = c.clean.size() / 3;
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], c.clean[3 * i + a]);
      hi[a] = std::max(hi[a], c.clean[3 * i + a]);
    }
  double big_r = 0.0;  // bounding-sphere radius: farthest point from the box centre
  for (std::size_t i = 0; i < n; ++i) {
    double d2 = 0.0;
    for (int a = 0; a < 3; ++a) {
      const double d = c.clean[3 * i + a] - 0.5 * (lo[a] + hi[a]);
      d2 += d * d;
    }
    big_r = std::max(big_r, std::sqrt(d2));
  }
  c.seed = kSeed + static_cast<std::uint32_t>(n);
  std::mt19937 g(c.seed);
  c.sd = frac * big_r;
  for (std::size_t i = 0; i < n; ++i) {
    c.x.push_back(c.clean[3 * i] + c.sd * gaussian(g));
    c.y.push_back(c.clean[3 * i + 1] + c.sd * gaussian(g));
    c.z.push_back(c.clean[3 * i + 2] + c.sd * gaussian(g));
  }
  return true;
}

class PunetGuard : public ::testing::TestWithParam<PunetCase> {};

TEST_P(PunetGuard, QuadricWidthBeatsTheMcmWidthAndTheBilateral) {
  const PunetCase pc = GetParam();
  PunetCell cell;
  if (!load_punet(pc.name, 0.03, cell)) {
    if (simfilter_test::in_ci()) FAIL() << "missing data file punet-mc5k/" << pc.name << ".xyz";
    GTEST_SKIP() << "data file punet-mc5k/" << pc.name << ".xyz not present";
  }
  const std::vector<double>&clean = cell.clean, &normal = cell.normal, &x = cell.x, &y = cell.y,
        &z = cell.z;
  const std::size_t n = x.size();
  ASSERT_GT(n, 1000u) << pc.name;
  const double sd = cell.sd;
  SCOPED_TRACE(std::string(pc.name) + " 3 %, seed " + std::to_string(cell.seed));
  const simfilter::PointCloud noisy = simfilter::make_cloud(x, y, z);
  simfilter::DenoiseParams dp;
  dp.backend = simfilter::Backend::Reference;
  simfilter::PointCloud ours = noisy;
  const simfilter::DenoiseReport rep = simfilter::denoise(ours, dp);
  ASSERT_FALSE(rep.mcm_steps.empty());
  EXPECT_EQ(rep.mcm_steps[0], 0);  // MCM stopped: the bilateral base ran
  // The width of before: one MCM step's displacement, median x 1.4826 x 2.
  simfilter::PointCloud step = noisy;
  simfilter::DenoiseParams sp = dp;
  sp.radius = rep.radius;
  sp.mcm_iterations = 1;
  simfilter::smooth(step, sp);
  std::vector<double> disp(n);
  for (std::size_t i = 0; i < n; ++i)
    disp[i] = std::hypot(step.absolute(i, 0) - x[i], step.absolute(i, 1) - y[i],
                         step.absolute(i, 2) - z[i]);
  std::nth_element(disp.begin(), disp.begin() + n / 2, disp.end());
  simfilter::PointCloud before = noisy;
  dp.radius = rep.radius;
  dp.base_sigma_n = 2.0 * 1.4826 * disp[n / 2];
  simfilter::denoise(before, dp);
  const double best_bil = best_bilateral(noisy, rep.radius, [&](const simfilter::PointCloud& c) {
    return surface_rmse(c, clean, normal);
  });
  const double a = surface_rmse(ours, clean, normal), b = surface_rmse(before, clean, normal);
  const std::string msg = "noisy " + std::to_string(surface_rmse(noisy, clean, normal)) +
                          ", denoise " + std::to_string(a) + " (width " +
                          std::to_string(rep.base_sigma_n) + "), MCM width " + std::to_string(b) +
                          " (" + std::to_string(dp.base_sigma_n) + "), bilateral " +
                          std::to_string(best_bil) + ", noise " + std::to_string(sd);
  std::printf("%s: %s\n", pc.name, msg.c_str());
  EXPECT_LT(a, pc.max_default_ratio * best_bil) << msg;
  EXPECT_LT(a, pc.max_gain_ratio * b) << msg;
}

INSTANTIATE_TEST_SUITE_P(Shapes, PunetGuard,
                         // Measured by this test: star 0.670 / 0.951, eight 0.583 / 0.849,
                         // duck 0.737 / 0.964, both runs with their third pass and the sides
                         // from visibility (star 0.665 / 0.948 before them, 0.735 / 0.905
                         // before the third pass); the bounds leave about 3 %.
                         ::testing::Values(PunetCase{"star", 0.69, 0.975},
                                           PunetCase{"eight", 0.60, 0.87},
                                           PunetCase{"duck", 0.75, 0.99}),
                         [](const ::testing::TestParamInfo<PunetCase>& i) {
                           return std::string(i.param.name);
                         });

// A sparse cloud at 3 % noise (noise estimate about 0.33 of the radius) gets a third pass, and it
// pays; at 1 % (0.12) it keeps two, and --passes 1 stays one.
TEST(NoisyExtraPass, AThirdPassWhereTheNoiseFillsTheBallOnlyThere) {
  for (const double frac : {0.03, 0.01}) {
    PunetCell cell;
    if (!load_punet("eight", frac, cell)) {
      if (simfilter_test::in_ci()) FAIL() << "missing data file punet-mc5k/eight.xyz";
      GTEST_SKIP() << "data file punet-mc5k/eight.xyz not present";
    }
    SCOPED_TRACE("eight " + std::to_string(frac) + ", seed " + std::to_string(cell.seed));
    const simfilter::PointCloud noisy = simfilter::make_cloud(cell.x, cell.y, cell.z);
    simfilter::DenoiseParams dp;
    dp.backend = simfilter::Backend::Reference;
    simfilter::PointCloud ours = noisy, two = noisy, one = noisy;
    const simfilter::DenoiseReport rep = simfilter::denoise(ours, dp);
    const double reading = rep.noise / rep.radius;
    dp.noisy_extra_pass = 0.0;
    const simfilter::DenoiseReport rep2 = simfilter::denoise(two, dp);
    dp.noisy_extra_pass = 0.18;
    dp.passes = 1;
    const simfilter::DenoiseReport rep1 = simfilter::denoise(one, dp);
    const double a = surface_rmse(ours, cell.clean, cell.normal);
    const double b = surface_rmse(two, cell.clean, cell.normal);
    const std::string msg = "default " + std::to_string(a) + " (" + std::to_string(rep.passes) +
                            " passes), two passes " + std::to_string(b) + ", noise / radius " +
                            std::to_string(reading);
    std::printf("eight %g: %s\n", frac, msg.c_str());
    EXPECT_EQ(rep.base, "bilateral") << msg;
    EXPECT_EQ(rep2.passes, 2) << msg;
    EXPECT_EQ(rep1.passes, 1) << msg;
    EXPECT_EQ(rep.mcm_steps.size(), static_cast<std::size_t>(rep.passes)) << msg;
    if (frac > 0.02) {
      EXPECT_GT(reading, 0.18) << msg;
      EXPECT_EQ(rep.passes, 3) << msg;
      // Measured by this test: 9.18e-3 against 11.39e-3 (0.806; 0.794 before the sides from
      // visibility, which both runs take); the bound, set with 3 % slack over 0.794, stays.
      EXPECT_LT(a, 0.82 * b) << msg;
    } else {
      EXPECT_LT(reading, 0.18) << msg;
      EXPECT_EQ(rep.passes, 2) << msg;
      EXPECT_EQ(a, b) << msg;  // the same two passes
    }
  }
}

// The PU-Net chair at `frac` noise, with the test's own noise: the default run (its progress
// fractions kept), the run at the same radius with both collapse checks off (the MCM base) and
// our better bilateral, each with its surface RMSE. `loaded` is false without the data file.
struct ChairRuns {
  bool loaded = false;
  std::string trace;
  simfilter::DenoiseReport rep, rm;  // default; both checks off
  simfilter::DenoiseReport sim;      // similarity_to (default parameters) of point 0
  double noisy = 0.0, ours = 0.0, mcm = 0.0, bilateral = 0.0;
  std::vector<double> progress;
  std::string msg;
};

ChairRuns run_chair(double frac) {
  ChairRuns c;
  PunetCell cell;
  if (!load_punet("chair", frac, cell)) return c;
  c.loaded = true;
  c.trace = "chair " + std::to_string(static_cast<int>(std::lround(100 * frac))) + " %, seed " +
            std::to_string(cell.seed);
  const simfilter::PointCloud noisy = simfilter::make_cloud(cell.x, cell.y, cell.z);
  auto rmse = [&](const simfilter::PointCloud& pc) {
    return surface_rmse(pc, cell.clean, cell.normal);
  };
  simfilter::DenoiseParams dp;
  dp.backend = simfilter::Backend::Reference;
  dp.progress = [&](const std::string&, double f) {
    c.progress.push_back(f);
    return true;
  };
  simfilter::PointCloud ours = noisy, mcm = noisy;
  c.rep = simfilter::denoise(ours, dp);
  dp.progress = nullptr;
  (void)simfilter::similarity_to(noisy, 0, dp, &c.sim);
  dp.radius = c.rep.radius;
  dp.mcm_collapse = 0.0;  // both checks off: the MCM base
  dp.output_collapse = 0.0;
  c.rm = simfilter::denoise(mcm, dp);
  c.bilateral = best_bilateral(noisy, c.rep.radius, rmse);
  c.noisy = rmse(noisy);
  c.ours = rmse(ours);
  c.mcm = rmse(mcm);
  c.msg = "noisy " + std::to_string(c.noisy) + ", denoise " + std::to_string(c.ours) +
          " (base reading " + std::to_string(c.rep.mcm_collapse_reading) + ", output reading " +
          std::to_string(c.rep.output_collapse_reading) + "), on the MCM base " +
          std::to_string(c.mcm) + ", bilateral " + std::to_string(c.bilateral);
  std::printf("%s: %s\n", c.trace.c_str(), c.msg.c_str());
  return c;
}

// Measured by the chair test below, plus slack: the cell is won against the bilateral, by
// 27 % here (26 % on the bench's noise) with the sides from visibility (12 % before them), where
// the MCM base lost by 63 %.
constexpr double kMaxCollapseGain = 0.48;   // default / the MCM base (measured 0.448)
constexpr double kMaxCollapseRatio = 0.77;  // default / bilateral (measured 0.730)

// The PU-Net chair at 1 % noise: MCM does not stop on it, but its thin legs and slats are
// pulled together, so the MCM base moves the median point 1.36 x the noise estimate
// (bench/quality, collapse). DenoiseParams::mcm_collapse (1.25) then takes the bilateral base.
// Its width is then collapse_sigma_n_scale x the estimate, which reads the thin parts as noise
// too. Bench: 1.702 -> 0.890 of the bilateral (1.003 at 2.5 x the estimate, 0.981 at 2.25).
TEST(PunetCollapse, ChairLeavesTheMcmBaseThatPullsItsPartsTogether) {
  const ChairRuns c = run_chair(0.01);
  if (!c.loaded) {
    if (simfilter_test::in_ci()) FAIL() << "missing data file punet-mc5k/chair.xyz";
    GTEST_SKIP() << "data file punet-mc5k/chair.xyz not present";
  }
  SCOPED_TRACE(c.trace);
  const std::string& msg = c.msg;
  ASSERT_FALSE(c.rep.mcm_steps.empty());
  ASSERT_FALSE(c.rm.mcm_steps.empty());
  EXPECT_EQ(c.rep.mcm_steps[0], 0) << msg;  // the bilateral base ran
  EXPECT_EQ(c.rm.mcm_steps[0], simfilter::DenoiseParams().mcm_iterations)
      << msg;  // MCM did not stop by itself
  EXPECT_EQ(c.rep.base, "bilateral") << msg;
  EXPECT_EQ(c.rep.base_reason, "MCM collapse") << msg;
  // The reading the check compared (bench: 1.36 on the bench's noise draw).
  EXPECT_GT(c.rep.mcm_collapse_reading, simfilter::DenoiseParams().mcm_collapse) << msg;
  EXPECT_GT(c.rep.noise, 0.0) << msg;
  EXPECT_EQ(c.rm.base, "mcm") << msg;
  EXPECT_EQ(c.rm.base_reason, "MCM kept") << msg;
  EXPECT_EQ(c.rm.mcm_collapse_reading, 0.0) << msg;  // the check is off
  EXPECT_EQ(c.sim.base, c.rep.base) << msg;          // similarity_to takes the same base
  EXPECT_EQ(c.sim.base_reason, c.rep.base_reason) << msg;
  EXPECT_LT(c.ours, kMaxCollapseGain * c.mcm) << msg;
  EXPECT_LT(c.ours, kMaxCollapseRatio * c.bilateral) << msg;
}

// Measured by the chair 2 % test below, plus slack (0.788 / 0.987 before the sides from
// visibility, which its rerun on the bilateral base takes).
constexpr double kMaxOutputGain = 0.77;   // default / the MCM base (measured 0.738)
constexpr double kMaxOutputRatio = 0.94;  // default / bilateral (measured 0.910)

// The PU-Net chair at 2 % noise: MCM neither stops nor moves the median point more than 1.25 x
// the noise estimate (0.92: its legs and slats are thinner than the noise is deep), but the first
// pass's output still sits further from the input than noise can put it (0.78 x the estimate,
// every other bench cloud on the MCM base 0.46-0.68). DenoiseParams::output_collapse (0.72) runs
// the pass again on the bilateral base, at collapse_sigma_n_scale x the estimate. Bench: 1.224 ->
// 0.979 of the bilateral.
TEST(PunetCollapse, ChairTwoPercentRerunsOnTheBilateralBaseWhenTheOutputMovedTooFar) {
  const ChairRuns c = run_chair(0.02);
  if (!c.loaded) {
    if (simfilter_test::in_ci()) FAIL() << "missing data file punet-mc5k/chair.xyz";
    GTEST_SKIP() << "data file punet-mc5k/chair.xyz not present";
  }
  SCOPED_TRACE(c.trace);
  const std::string& msg = c.msg;
  const simfilter::DenoiseParams dp;
  const simfilter::DenoiseReport& rep = c.rep;
  ASSERT_FALSE(c.progress.empty());  // the first pass ran twice: progress held, not reset
  EXPECT_TRUE(std::is_sorted(c.progress.begin(), c.progress.end())) << "progress went backwards";
  EXPECT_EQ(c.progress.back(), 1.0);
  EXPECT_EQ(rep.base, "bilateral") << msg;
  EXPECT_EQ(rep.base_reason, "output collapse") << msg;
  EXPECT_GT(rep.output_collapse_reading, dp.output_collapse) << msg;
  EXPECT_LT(rep.mcm_collapse_reading, dp.mcm_collapse) << msg;  // the base check did not fire
  EXPECT_EQ(rep.mcm_steps, std::vector<int>(static_cast<std::size_t>(dp.passes), 0)) << msg;
  // The rerun's width is the collapse one: the thin parts read as noise in the estimate too.
  EXPECT_NEAR(rep.base_sigma_n, dp.collapse_sigma_n_scale * rep.noise, 1e-6 * rep.noise) << msg;
  EXPECT_EQ(c.rm.base, "mcm") << msg;
  EXPECT_EQ(c.rm.output_collapse_reading, 0.0) << msg;  // the check is off: not read
  // similarity_to (the Fig. 6 map) reads the descriptors of the base denoise filters with.
  EXPECT_EQ(c.sim.base, rep.base) << msg;
  EXPECT_EQ(c.sim.base_reason, rep.base_reason) << msg;
  EXPECT_EQ(c.sim.output_collapse_reading, rep.output_collapse_reading) << msg;
  EXPECT_EQ(c.sim.base_sigma_n, rep.base_sigma_n) << msg;
  EXPECT_LT(c.ours, kMaxOutputGain * c.mcm) << msg;
  EXPECT_LT(c.ours, kMaxOutputRatio * c.bilateral) << msg;
}

}  // namespace
