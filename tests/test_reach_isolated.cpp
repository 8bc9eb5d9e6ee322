// test_reach_isolated.cpp: isolated points (fewer than 4 in their ball) moved onto their
// neighbours' plane after the passes when they lie within the noise's reach, points further
// off kept, and the CLI's switch and report.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "simfilter/cloud.hpp"
#include "simfilter/denoise.hpp"
#include "simfilter/io.hpp"
#include "support/test_support.hpp"

namespace {

constexpr double kRadius = 0.03;   // the filter's ball, given so that the offsets below are exact
constexpr double kNoisy = 0.0075;  // plane noise (every coordinate) a quarter of the radius
constexpr double kQuiet = 0.002;   // plane noise for which 1.5 radii are 22 deviations

struct Scene {
  std::vector<double> x, y, z;
  std::vector<std::size_t> tails;  // `offset` off the plane: nobody else in their ball
  std::size_t far_stray = 0;       // 10 radii off: no 16 points within 4 radii
  std::size_t near_stray = 0;      // 3 radii off: 16 neighbours found, but their plane too far
};

// A unit square z = 0 of 20,000 points with noise sigma, then the planted points in its middle.
Scene scene(unsigned seed, double sigma, double offset) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0), mid(0.25, 0.75);
  std::normal_distribution<double> e(0.0, sigma);
  Scene s;
  for (int i = 0; i < 20000; ++i) {
    s.x.push_back(u(g) + e(g));
    s.y.push_back(u(g) + e(g));
    s.z.push_back(e(g));
  }
  auto add = [&](double h) {
    s.x.push_back(mid(g));
    s.y.push_back(mid(g));
    s.z.push_back(h);
    return s.x.size() - 1;
  };
  for (int i = 0; i < 6; ++i) s.tails.push_back(add(i % 2 ? -offset : offset));
  s.far_stray = add(10.0 * kRadius);
  s.near_stray = add(3.0 * kRadius);
  return s;
}

// Absolute coordinate a (0 = x, 1 = y, 2 = z) of point i: the cloud stores it relative to
// its origin.
double at(const simfilter::PointCloud& c, std::size_t i, int a) {
  const std::vector<float>& v = a == 0 ? c.x : a == 1 ? c.y : c.z;
  return c.origin[a] + static_cast<double>(v[i]);
}

// A scene denoised by the reference backend at the fixed radius: input, output and report.
struct Denoised {
  Scene s;
  simfilter::PointCloud in, out;
  simfilter::DenoiseReport rep;
};

Denoised denoised(unsigned seed, double sigma, double offset, bool reach = true) {
  Denoised d;
  d.s = scene(seed, sigma, offset);
  d.in = simfilter::make_cloud(d.s.x, d.s.y, d.s.z);
  d.out = d.in;
  simfilter::DenoiseParams p;
  p.backend = simfilter::Backend::Reference;
  p.radius = kRadius;
  p.reach_isolated = reach;
  d.rep = simfilter::denoise(d.out, p);
  return d;
}

TEST(ReachIsolated, MovesNoiseTailsOntoThePlaneAndKeepsStrayPoints) {
  // 1.4 radii = 5.6 deviations off the plane: within 2 radii and 8 x the noise, so noise.
  const unsigned seed = 5100;
  const Denoised d = denoised(seed, kNoisy, 1.4 * kRadius);
  const Scene& s = d.s;
  const simfilter::PointCloud &in = d.in, &c = d.out;
  const simfilter::DenoiseReport& rep = d.rep;
  ASSERT_EQ(c.size(), s.x.size()) << "seed " << seed;
  // The plane's own tails are isolated and reached too.
  EXPECT_GE(rep.isolated, s.tails.size() + 2) << "seed " << seed;
  EXPECT_GE(rep.reached, s.tails.size()) << "seed " << seed;
  EXPECT_LE(rep.reached, rep.isolated - 2) << "seed " << seed;
  for (std::size_t i : s.tails) {
    // Onto the plane of the 16 nearest filtered points: within a deviation of it (the filtered
    // points keep about a third of the noise), from 5.6 deviations; along its normal, which
    // tilts by at most the noise over the 16 points' extent.
    EXPECT_LT(std::fabs(at(c, i, 2)), kNoisy) << "point " << i << ", seed " << seed;
    EXPECT_LT(std::hypot(at(c, i, 0) - s.x[i], at(c, i, 1) - s.y[i]), 0.25 * kRadius)
        << "point " << i << ", seed " << seed;
  }
  for (std::size_t i : {s.far_stray, s.near_stray}) {  // bit for bit where they were
    EXPECT_EQ(c.x[i], in.x[i]) << "point " << i << ", seed " << seed;
    EXPECT_EQ(c.y[i], in.y[i]) << "point " << i << ", seed " << seed;
    EXPECT_EQ(c.z[i], in.z[i]) << "point " << i << ", seed " << seed;
  }
}

TEST(ReachIsolated, KeepsPointsBeyondTheNoisesReach) {
  // The same 1.5 radii over a quieter plane are 22 deviations: a point of its own (a wire
  // over the ground), kept although its neighbours' plane is within 2 radii.
  const unsigned seed = 5150;
  const Denoised d = denoised(seed, kQuiet, 1.5 * kRadius);
  EXPECT_GE(d.rep.isolated, d.s.tails.size() + 2) << "seed " << seed;
  EXPECT_EQ(d.rep.reached, 0u) << "seed " << seed;
  for (std::size_t i : d.s.tails)
    EXPECT_EQ(d.out.z[i], d.in.z[i]) << "point " << i << ", seed " << seed;
}

TEST(ReachIsolated, SwitchedOffLeavesThemWhereTheyWere) {
  const unsigned seed = 5200;
  const Denoised d = denoised(seed, kNoisy, 1.4 * kRadius, false);
  EXPECT_EQ(d.rep.reached, 0u) << "seed " << seed;
  for (std::size_t i : d.s.tails)
    EXPECT_EQ(d.out.z[i], d.in.z[i]) << "point " << i << ", seed " << seed;
}

TEST(ReachIsolated, CliReportsItAndZeroTurnsItOff) {
  const unsigned seed = 5300;
  const Scene s = scene(seed, kNoisy, 1.4 * kRadius);
  const std::string in = simfilter_test::tmp("reach_in.ply");
  const std::string out = simfilter_test::tmp("reach_out.ply");
  simfilter::write_cloud(in, simfilter::make_cloud(s.x, s.y, s.z));
  const std::string base = simfilter_test::reference_denoise_args(in, out, kRadius);
  std::string text;
  ASSERT_EQ(simfilter_test::run_cli(base, &text), 0) << text;
  EXPECT_GE(simfilter_test::json_number(text, "reached"), static_cast<double>(s.tails.size()))
      << text << "\nseed " << seed;
  ASSERT_EQ(simfilter_test::run_cli(base + " --reach-isolated 0", &text), 0) << text;
  EXPECT_NE(text.find("\"reached\":0,"), std::string::npos) << text << "\nseed " << seed;
  const simfilter::PointCloud kept = simfilter::read_cloud(out);
  for (std::size_t i : s.tails)  // as written: float coordinates, 1e-6 of the offset
    EXPECT_NEAR(at(kept, i, 2), s.z[i], 1e-6) << "point " << i << ", seed " << seed;
}

}  // namespace
