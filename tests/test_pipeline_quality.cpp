// test_pipeline_quality.cpp: the filter on a synthetic noisy cube against its two baselines.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <simfilter/denoise.hpp>

#include "support/test_support.hpp"

namespace {

using namespace simfilter;

using simfilter_test::cube_surface_distance;  // of [-1, 1]^3

struct NoisyCube {
  PointCloud cloud;
  std::vector<char> near_edge;  ///< clean sample within 2% of the side (0.04) of an edge
};

// n uniform samples of the cube's surface, Gaussian noise of 0.5% of the bounding-box diagonal.
NoisyCube make_noisy_cube(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> face(0, 5);
  std::normal_distribution<double> g(0.0, 0.005 * 2.0 * std::sqrt(3.0));
  std::vector<double> x, y, z;
  NoisyCube c;
  for (std::size_t i = 0; i < n; ++i) {
    const int f = face(rng);
    double p[3] = {u(rng), u(rng), u(rng)};
    p[f / 2] = (f % 2) ? 1.0 : -1.0;
    int close = 0;
    for (double v : p) close += std::fabs(v) >= 1.0 - 0.04 ? 1 : 0;
    c.near_edge.push_back(close >= 2 ? 1 : 0);
    x.push_back(p[0] + g(rng));
    y.push_back(p[1] + g(rng));
    z.push_back(p[2] + g(rng));
  }
  c.cloud = make_cloud(x, y, z);
  return c;
}

struct Rmse {
  double all = 0.0, edge = 0.0;
};

Rmse rmse(const NoisyCube& c, const PointCloud& p) {
  double s = 0.0, se = 0.0;
  std::size_t ne = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double d = cube_surface_distance(p.absolute(i, 0), p.absolute(i, 1), p.absolute(i, 2));
    s += d * d;
    if (c.near_edge[i]) se += d * d, ++ne;
  }
  return {std::sqrt(s / static_cast<double>(p.size())), std::sqrt(se / static_cast<double>(ne))};
}

TEST(PipelineQuality, NoisyCubeBeatsSmoothAndBilateral) {
  const std::uint64_t seed = 20120616;
  const NoisyCube cube = make_noisy_cube(50000, seed);
  const Rmse noisy = rmse(cube, cube.cloud);

  PointCloud filtered = cube.cloud;
  DenoiseParams p;
  p.backend = Backend::Reference;
  const DenoiseReport rep = denoise(filtered, p);
  const Rmse ours = rmse(cube, filtered);

  DenoiseParams sp = p;
  sp.radius = rep.radius;  // the same radius for every filter (paper section 8)
  PointCloud smoothed = cube.cloud;
  smooth(smoothed, sp);
  const Rmse mcm = rmse(cube, smoothed);

  // The bilateral at its better iteration count (1 or 3), same radius.
  Rmse bil{1e9, 1e9};
  for (int it : {1, 3}) {
    BilateralParams bp;
    bp.backend = Backend::Reference;
    bp.radius = rep.radius;
    bp.iterations = it;
    PointCloud b = cube.cloud;
    bilateral(b, bp);
    const Rmse e = rmse(cube, b);
    if (e.all < bil.all) bil = e;
  }
  std::printf(
      "cube 50k seed %llu r %.4f sigma %.5f: RMSE noisy %.5f (edge %.5f), denoise %.5f "
      "(%.5f), smooth %.5f (%.5f), bilateral %.5f (%.5f)\n",
      static_cast<unsigned long long>(seed), rep.radius, rep.sigma, noisy.all, noisy.edge, ours.all,
      ours.edge, mcm.all, mcm.edge, bil.all, bil.edge);
  EXPECT_LE(ours.all, 0.4 * noisy.all) << "seed " << seed;  // drops by at least 60%
  EXPECT_LT(ours.edge, mcm.edge) << "seed " << seed;
  EXPECT_LT(ours.edge, bil.edge) << "seed " << seed;
  EXPECT_LT(ours.all, bil.all) << "seed " << seed;
}

// Every variant the CLI offers must still denoise: RMSE at least halved on a smaller cube.
struct Variant {
  const char* name;
  void (*apply)(DenoiseParams&);
};

class PipelineVariants : public ::testing::TestWithParam<Variant> {};

TEST_P(PipelineVariants, HalvesTheRmseOnASmallNoisyCube) {
  const std::uint64_t seed = 77;
  const NoisyCube cube = make_noisy_cube(20000, seed);
  DenoiseParams p;
  p.backend = Backend::Reference;
  GetParam().apply(p);
  PointCloud c = cube.cloud;
  denoise(c, p);
  const double before = rmse(cube, cube.cloud).all, after = rmse(cube, c).all;
  EXPECT_LT(after, 0.5 * before) << GetParam().name << " seed " << seed;
}

INSTANTIATE_TEST_SUITE_P(
    Cube, PipelineVariants,
    ::testing::Values(
        Variant{"rbf", [](DenoiseParams& p) { p.interpolation = Interpolation::RbfSolve; }},
        Variant{"graph",
                [](DenoiseParams& p) { p.descriptor_value = DescriptorValue::HeightOfGraph; }},
        Variant{"inverse_density", [](DenoiseParams& p) { p.mcm_inverse_density = true; }},
        Variant{"grid3", [](DenoiseParams& p) { p.grid = 3; }},
        Variant{"two_passes", [](DenoiseParams& p) { p.passes = 2; }},
        Variant{"search2", [](DenoiseParams& p) { p.search = 2; }}),
    [](const ::testing::TestParamInfo<Variant>& i) { return std::string(i.param.name); });

}  // namespace
