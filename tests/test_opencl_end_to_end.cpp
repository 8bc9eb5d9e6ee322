// test_opencl_end_to_end.cpp: the whole filter (and MCM alone, and the bilateral baseline) run by
// the shared orchestration on the OpenCL backend agrees with the reference backend.
//
// Criterion (issue 5): |p_opencl - p_reference| <= 1e-4 r for at least 99.9% of the points, and
// no point beyond 0.05 r, at the default parameters (two passes over the 125-cell block) and in
// the paper's setting (one pass, 27 cells). On PoCL every stage is bit-identical (exp() included:
// sf_exp of sf_geom.h), so the outputs are too. On a device that rounds differently, the first
// pass agrees to a few 1e-6 r and a second pass can amplify that where a neighbour sits on an
// MCM ball's boundary: on fandisk100k with the device's own exp(), 0.14% of the points moved by
// up to 1e-2 r (bench/RESULTS_opencl.md). DenoiseParams::mcm_taper makes that decision continuous.
#include <simfilter/cloud.hpp>
#include <simfilter/denoise.hpp>

#include "test_opencl_support.hpp"

namespace {

using namespace ocl_test;

constexpr double kCloseFraction = 0.999;  // points within kClose
constexpr double kClose = 1e-4;           // in units of r
constexpr double kFar = 0.05;             // no point beyond, in units of r

simfilter::PointCloud to_cloud(const Cloud& c) {
  std::vector<double> x(c.x.begin(), c.x.end()), y(c.y.begin(), c.y.end()),
      z(c.z.begin(), c.z.end());
  return simfilter::make_cloud(x, y, z);
}

// Compares two runs' outputs in units of the radius and prints the statistics.
// Returns the statistics (max, p99.9).
ErrorStats compare_outputs(const simfilter::PointCloud& a, const simfilter::PointCloud& b, double r,
                           const std::string& what) {
  EXPECT_EQ(a.size(), b.size());
  if (a.size() != b.size()) return {};
  std::vector<double> e;
  for (std::size_t i = 0; i < a.size(); ++i)
    e.push_back(dist3(a.x, a.y, a.z, b.x, b.y, b.z, i) / r);
  const ErrorStats s = error_stats(e);
  const std::size_t close = static_cast<std::size_t>(
      std::count_if(e.begin(), e.end(), [](double v) { return v <= kClose; }));
  std::printf("  %s (in units of r = %g)\n", describe(what, s).c_str(), r);
  EXPECT_GE(static_cast<double>(close), kCloseFraction * static_cast<double>(a.size()))
      << what << ": " << a.size() - close << " points beyond " << kClose << " r";
  EXPECT_LE(s.max, kFar) << what;
  return s;
}

struct Case {
  std::string name;
  Cloud cloud;
};

Case make_case(const std::string& name) {
  Case c{name, {}};
  if (name == "cube")
    c.cloud = noisy_cube(20000, 0.005f * 1.7320508f, 3);
  else if (name == "cylinder")
    c.cloud = noisy_cylinder(20000, 0.005f * 1.5f, 5);
  else if (name == "slab")  // thin walls: the bilateral base with its width under their gap
    c.cloud = noisy_slab(8000, 0.02f, 0.02f / 6.f, 7);
  else if (name == "chair") {  // thin parts: the first pass runs again (output_collapse)
    c.cloud = load_ascii("punet-mc5k/chair.xyz", 1);
    double big_r = 0.0;  // bounding-sphere radius (load_ascii centred the box)
    for (std::size_t i = 0; i < c.cloud.size(); ++i)
      big_r = std::max(big_r, std::sqrt(double(c.cloud.x[i]) * c.cloud.x[i] +
                                        double(c.cloud.y[i]) * c.cloud.y[i] +
                                        double(c.cloud.z[i]) * c.cloud.z[i]));
    std::mt19937 rng(11);
    std::normal_distribution<float> g(0.f, static_cast<float>(0.02 * big_r));  // 2 %
    for (std::size_t i = 0; i < c.cloud.size(); ++i) {
      c.cloud.x[i] += g(rng);
      c.cloud.y[i] += g(rng);
      c.cloud.z[i] += g(rng);
    }
  } else if (name == "fandisk")
    c.cloud = load_ascii("boulch-pcpnet-shapes/fandisk100k.xyz", 4);
  else
    c.cloud = load_ascii("stanford-bunny-scans/bun000.ply", 2);
  return c;
}

class EndToEnd : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    OCL_REQUIRE_DEVICE();
    c_ = make_case(GetParam());
    if (c_.cloud.size() == 0) {
      if (simfilter_test::in_ci())
        FAIL() << "CI=true but the data for " << GetParam() << " is missing";
      GTEST_SKIP() << "data for " << GetParam() << " missing";
    }
  }
  Case c_;
};

// Two runs of denoise() at the given parameters, reference then OpenCL, compared; returns the
// reference's report.
simfilter::DenoiseReport expect_denoise_agrees(const Cloud& cloud, simfilter::DenoiseParams p,
                                               const std::string& what) {
  simfilter::PointCloud ref = to_cloud(cloud), ocl = ref;
  p.backend = simfilter::Backend::Reference;
  const simfilter::DenoiseReport rr = simfilter::denoise(ref, p);
  p.backend = simfilter::Backend::OpenCL;
  p.context = shared_compute_context();  // kernels compiled once per test binary
  const simfilter::DenoiseReport ro = simfilter::denoise(ocl, p);
  EXPECT_EQ(rr.backend, "reference");
  EXPECT_EQ(ro.backend, "opencl");
  EXPECT_FALSE(ro.device.empty());
  EXPECT_EQ(rr.radius, ro.radius);
  EXPECT_EQ(rr.isolated, ro.isolated);
  EXPECT_EQ(rr.degenerate, ro.degenerate);
  // The thin-wall test reads the input on the host, before any stage: the same on both.
  EXPECT_EQ(rr.thin_walls, ro.thin_walls);
  EXPECT_EQ(rr.wall_gap, ro.wall_gap);
  // The base choice: the same base for the same reason (its readings come from bit-identical
  // first-pass stages on PoCL).
  EXPECT_EQ(rr.base, ro.base);
  EXPECT_EQ(rr.base_reason, ro.base_reason);
  EXPECT_EQ(rr.noise, ro.noise);
  // The sides from visibility are read on the host over the first bilateral base's input tree.
  EXPECT_EQ(rr.visibility, ro.visibility);
  EXPECT_EQ(rr.sides_from, ro.sides_from);
  EXPECT_NEAR(rr.output_collapse_reading, ro.output_collapse_reading,
              kClose * rr.radius / std::max(rr.noise, 1e-30));
  if (p.passes == 1) {
    // sigma comes from a median of |<V, n>| over bit-identical MCM and normals; the early MCM
    // stop from medians of bit-identical step displacements.
    EXPECT_EQ(rr.sigma, ro.sigma);
    EXPECT_EQ(rr.mcm_steps, ro.mcm_steps);
  } else {
    // Later passes start from outputs within kClose r of each other (asserted below), so each
    // |<V, n>| and hence the median moves by about that much at most, times the sigma scale.
    EXPECT_NEAR(rr.sigma, ro.sigma, p.sigma_scale * 1.4826 * kClose * rr.radius);
  }
  // Every kernel stage reports its profiled device time.
  for (const auto& s : ro.stages) {
    if (s.name == "mcm" || s.name == "normals" || s.name == "similarity") {
      EXPECT_GT(s.device_seconds, 0.0) << s.name;
    }
  }
  compare_outputs(ref, ocl, rr.radius, what);
  return rr;
}

// The product's path: every parameter at its default.
TEST_P(EndToEnd, DenoiseAgreesAtDefaults) {
  const simfilter::DenoiseParams p;
  SCOPED_TRACE("search " + std::to_string(p.search) + ", passes " + std::to_string(p.passes));
  const simfilter::DenoiseReport r =
      expect_denoise_agrees(c_.cloud, p, c_.cloud.name + " denoise (defaults)");
  // Only the slab has walls thinner than the ball (and so runs on the bilateral base).
  EXPECT_EQ(r.wall_gap > 0.0, GetParam() == "slab") << r.thin_walls;
  // Only the chair's first pass is run again, on the bilateral base.
  EXPECT_EQ(r.base_reason == "output collapse", GetParam() == "chair")
      << r.base_reason << ", output reading " << r.output_collapse_reading;
  // On the bilateral base the sides come from visibility, except on the bunny's range scan,
  // which the views see from both sides.
  if (r.base == "bilateral") {
    EXPECT_EQ(r.sides_from == "visibility", GetParam() != "bunny") << r.visibility;
  }
}

// One pass over the 27-cell block (the paper's setting): no pass starts from differing inputs.
TEST_P(EndToEnd, DenoiseAgreesOnePass) {
  simfilter::DenoiseParams p;
  p.search = 1;
  p.passes = 1;
  expect_denoise_agrees(c_.cloud, p, c_.cloud.name + " denoise (search 1, one pass)");
}

// The bilateral smooth base (orchestration over the shared bilateral and MCM stages).
TEST_P(EndToEnd, DenoiseAgreesWithBilateralBase) {
  simfilter::DenoiseParams p;
  p.search = 1;
  p.passes = 1;
  p.base = simfilter::SmoothBase::Bilateral;
  expect_denoise_agrees(c_.cloud, p, c_.cloud.name + " denoise (bilateral base, one pass)");
}

TEST_P(EndToEnd, SmoothAndBilateralAgree) {
  simfilter::PointCloud ref = to_cloud(c_.cloud), ocl = ref;
  simfilter::DenoiseParams p;
  p.backend = simfilter::Backend::Reference;
  const simfilter::DenoiseReport rr = simfilter::smooth(ref, p);
  p.backend = simfilter::Backend::OpenCL;
  p.context = shared_compute_context();
  simfilter::smooth(ocl, p);
  compare_outputs(ref, ocl, rr.radius, c_.cloud.name + " smooth (mcm)");

  simfilter::PointCloud bref = to_cloud(c_.cloud), bocl = bref;
  simfilter::BilateralParams bp;
  bp.iterations = 2;
  bp.backend = simfilter::Backend::Reference;
  const simfilter::DenoiseReport br = simfilter::bilateral(bref, bp);
  bp.backend = simfilter::Backend::OpenCL;
  bp.context = shared_compute_context();
  simfilter::bilateral(bocl, bp);
  compare_outputs(bref, bocl, br.radius, c_.cloud.name + " bilateral");
}

// A kept context compiles its program once: a second run builds nothing, and gives the same bits.
// Every kernel file is in one program (one build per run, not one per file: the driver's cost
// per build dominated small clouds), so a run with the same parameters builds exactly one.
TEST(EndToEndContext, ReusedContextCompilesOnce) {
  OCL_REQUIRE_DEVICE();
  auto ctx = simfilter::make_compute_context(shared_context()->device().selector());
  const Cloud c = noisy_cube(3000, 0.01f, 9);
  simfilter::DenoiseParams p;
  p.backend = simfilter::Backend::OpenCL;
  p.context = ctx;
  simfilter::PointCloud a = to_cloud(c), b = a;
  const auto ra = simfilter::denoise(a, p);
  const int builds = ctx->cl->builds();
  EXPECT_EQ(builds, 1);  // mcm, normals, frames, descriptors, similarity, bilateral: one program
  const auto rb = simfilter::denoise(b, p);
  EXPECT_EQ(ctx->cl->builds(), builds);
  // The build and the kernels' first launches are reported as a stage of their own, and only
  // where they happened: the second run has nothing to compile.
  auto compile_seconds = [](const simfilter::DenoiseReport& r) {
    for (const auto& s : r.stages)
      if (s.name == "compile") return s.seconds;
    return -1.0;
  };
  EXPECT_GT(compile_seconds(ra), 0.0);
  EXPECT_EQ(compile_seconds(rb), -1.0);
  EXPECT_EQ(ra.device, rb.device);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.z, b.z);
  // Other stage constants (a grid of 5) are another program; the first stays cached.
  p.grid = 5;
  simfilter::denoise(b, p);
  EXPECT_EQ(ctx->cl->builds(), builds + 1);
  p.grid = 4;
  simfilter::denoise(b, p);
  EXPECT_EQ(ctx->cl->builds(), builds + 1);
  // Backend::Reference ignores the context.
  p.backend = simfilter::Backend::Reference;
  EXPECT_EQ(simfilter::denoise(b, p).backend, "reference");
}

// DenoiseParams::opencl_tiles = false runs the ball kernels' per-point forms (a fresh context
// each way records which kernels ran) and gives the tiled run's output bit for bit, on both
// smooth bases and in the bilateral filter.
TEST(EndToEndContext, PerPointKernelsGiveTheTiledOutput) {
  OCL_REQUIRE_DEVICE();
  const std::uint32_t seed = 12;
  SCOPED_TRACE("seed " + std::to_string(seed));
  const Cloud c = noisy_cube(3000, 0.01f, seed);
  const std::string selector = shared_context()->device().selector();
  for (auto base : {simfilter::SmoothBase::Mcm, simfilter::SmoothBase::Bilateral}) {
    SCOPED_TRACE(base == simfilter::SmoothBase::Mcm ? "MCM base" : "bilateral base");
    std::set<std::string> ran[2];
    simfilter::PointCloud out[2];
    for (int tiles = 0; tiles < 2; ++tiles) {
      simfilter::DenoiseParams p;
      p.backend = simfilter::Backend::OpenCL;
      p.base = base;
      p.context = simfilter::make_compute_context(selector);
      p.opencl_tiles = tiles == 1;
      out[tiles] = to_cloud(c);
      simfilter::denoise(out[tiles], p);
      ran[tiles] = p.context->cl->launched_kernels();
    }
    const char* step = base == simfilter::SmoothBase::Mcm ? "mcm_moments" : "bilateral_step";
    for (std::string k :
         {std::string(step), std::string("normals_moments"), std::string("frames_moments")}) {
      EXPECT_EQ(ran[0].count(k), 1u) << k << " not run with opencl_tiles = false";
      EXPECT_EQ(ran[0].count(k + "_tiles"), 0u) << k << "_tiles run with opencl_tiles = false";
      EXPECT_EQ(ran[1].count(k + "_tiles"), 1u) << k << "_tiles not run by default";
      EXPECT_EQ(ran[1].count(k), 0u) << k << " run by default";
    }
    EXPECT_EQ(out[0].x, out[1].x);
    EXPECT_EQ(out[0].y, out[1].y);
    EXPECT_EQ(out[0].z, out[1].z);
  }
  simfilter::PointCloud b[2];
  for (int tiles = 0; tiles < 2; ++tiles) {
    simfilter::BilateralParams p;
    p.backend = simfilter::Backend::OpenCL;
    p.context = shared_compute_context();
    p.opencl_tiles = tiles == 1;
    p.iterations = 2;
    b[tiles] = to_cloud(c);
    simfilter::bilateral(b[tiles], p);
  }
  EXPECT_EQ(b[0].x, b[1].x);
  EXPECT_EQ(b[0].y, b[1].y);
  EXPECT_EQ(b[0].z, b[1].z);
}

// Backend::Auto (the default) runs the kernels where a device exists, and says which one.
TEST(EndToEndContext, AutoPicksOpenCL) {
  OCL_REQUIRE_DEVICE();
  simfilter::PointCloud c = to_cloud(noisy_cube(2000, 0.01f, 13));
  const simfilter::DenoiseReport r = simfilter::denoise(c);
  EXPECT_EQ(r.backend, "opencl");
  EXPECT_EQ(r.device, simfilter::ocl::select_device().name);
  EXPECT_TRUE(r.notice.empty()) << r.notice;
}

INSTANTIATE_TEST_SUITE_P(Clouds, EndToEnd,
                         ::testing::Values("cube", "cylinder", "fandisk", "bunny", "slab",
                                           "chair"));

}  // namespace
