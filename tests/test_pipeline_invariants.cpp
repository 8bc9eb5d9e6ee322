// test_pipeline_invariants.cpp: invariants of the whole filter (plane, translation, rotations,
// count/order/properties, finiteness, invalid points, cancellation, dumps).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <simfilter/denoise.hpp>
#include <simfilter/error.hpp>
#include <simfilter/io.hpp>
#include <simfilter/octree.hpp>
#include <utility>

#include "support/test_support.hpp"

namespace {

using namespace simfilter;

using simfilter_test::noisy_cube;

DenoiseParams reference_params() {
  DenoiseParams p;
  p.backend = Backend::Reference;
  // The invariants below were measured on one pass over the 27-cell block; pin them.
  p.search = 1;
  p.passes = 1;
  return p;
}

TEST(PipelineInvariants, NoiseFreePlaneDoesNotMove) {
  // A tilted plane, randomly sampled: every stage sees an exact plane (to float rounding).
  const std::uint64_t seed = 101;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> x, y, z;
  for (int i = 0; i < 20000; ++i) {
    const double a = u(rng), b = u(rng);
    x.push_back(a);
    y.push_back(b);
    z.push_back(0.3 * a - 0.2 * b + 0.5);
  }
  PointCloud c = make_cloud(x, y, z);
  const PointCloud in = c;
  const DenoiseReport rep = denoise(c, reference_params());
  double worst = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i)
    for (int ax = 0; ax < 3; ++ax)
      worst = std::max(worst, std::fabs(c.absolute(i, ax) - in.absolute(i, ax)));
  EXPECT_LT(worst, 1e-5 * rep.radius) << "seed " << seed << " r " << rep.radius;
  EXPECT_GT(rep.radius, 0.0);
}

TEST(PipelineInvariants, TranslationTranslatesTheOutput) {
  const std::uint64_t seed = 202;
  std::vector<double> x, y, z;
  noisy_cube(8000, 0.01, seed, x, y, z);
  PointCloud a = make_cloud(x, y, z);
  const double t[3] = {12345.5, -6789.25, 250000.125};  // georeferenced-like offsets
  for (std::size_t i = 0; i < x.size(); ++i) x[i] += t[0], y[i] += t[1], z[i] += t[2];
  PointCloud b = make_cloud(x, y, z);
  const DenoiseReport ra = denoise(a, reference_params());
  const DenoiseReport rb = denoise(b, reference_params());
  EXPECT_EQ(ra.radius, rb.radius);
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int ax = 0; ax < 3; ++ax)
      worst = std::max(worst, std::fabs((b.absolute(i, ax) - t[ax]) - a.absolute(i, ax)));
  // Centring in double makes the float32 work identical; only the double offsets round.
  EXPECT_LT(worst, 1e-9 * 250000.0 + 1e-7) << "seed " << seed;
}

// Noisy cube plus 8 isolated markers at (+-A, +-A, +-A) so the bounding box is an exact cube
// centred at the origin: a 90-degree rotation about z then maps octree cells onto cells.
PointCloud cube_with_markers(std::size_t n, std::uint64_t seed, bool rotate) {
  std::vector<double> x, y, z;
  noisy_cube(n, 0.01, seed, x, y, z);
  for (int m = 0; m < 8; ++m) {
    x.push_back((m & 1) ? 1.5 : -1.5);
    y.push_back((m & 2) ? 1.5 : -1.5);
    z.push_back((m & 4) ? 1.5 : -1.5);
  }
  if (rotate)
    for (std::size_t i = 0; i < x.size(); ++i) {  // (x, y) -> (-y, x), exact in floating point
      const double xi = x[i];
      x[i] = -y[i];
      y[i] = xi;
    }
  return make_cloud(x, y, z);
}

TEST(PipelineInvariants, RotationByNinetyDegreesRotatesTheOutput) {
  const std::uint64_t seed = 303;
  PointCloud a = cube_with_markers(8000, seed, false);
  PointCloud b = cube_with_markers(8000, seed, true);
  const DenoiseReport ra = denoise(a, reference_params());
  const DenoiseReport rb = denoise(b, reference_params());
  EXPECT_EQ(ra.radius, rb.radius);
  std::vector<double> diff;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double ex = -a.absolute(i, 1), ey = a.absolute(i, 0), ez = a.absolute(i, 2);
    diff.push_back(std::max({std::fabs(b.absolute(i, 0) - ex), std::fabs(b.absolute(i, 1) - ey),
                             std::fabs(b.absolute(i, 2) - ez)}));
  }
  std::sort(diff.begin(), diff.end());
  const double r = ra.radius;
  // Same balls, same candidate sets; only the summation order inside them changes, so every
  // point agrees to float rounding amplified by the eigen-solves and the T = 8 MCM steps
  // (measured: 99.9% within 1.1e-6 r, max 4.3e-6 r).
  const double q999 = diff[diff.size() * 999 / 1000];
  EXPECT_LT(q999, 1e-5 * r) << "seed " << seed;
  EXPECT_LT(diff.back(), 1e-4 * r) << "seed " << seed;
  RecordProperty("max_diff_over_r", std::to_string(diff.back() / r));
  std::printf("90-degree rotation: max |diff| = %.3g r, 99.9%% = %.3g r\n", diff.back() / r,
              q999 / r);
}

// Rotation by an arbitrary angle about an arbitrary axis through the centre.
PointCloud rotated_cube(std::size_t n, std::uint64_t seed, const double R[3][3]) {
  std::vector<double> x, y, z;
  noisy_cube(n, 0.01, seed, x, y, z);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double p[3] = {x[i], y[i], z[i]};
    x[i] = R[0][0] * p[0] + R[0][1] * p[1] + R[0][2] * p[2];
    y[i] = R[1][0] * p[0] + R[1][1] * p[1] + R[1][2] * p[2];
    z[i] = R[2][0] * p[0] + R[2][1] * p[1] + R[2][2] * p[2];
  }
  return make_cloud(x, y, z);
}

struct RotationDiff {
  double rms = 0.0, max = 0.0, q99 = 0.0;
};

RotationDiff arbitrary_rotation_diff(std::size_t n, std::uint64_t seed, int search,
                                     double* radius) {
  const double ang = 0.7, s = std::sin(ang), c = std::cos(ang);
  double ax[3] = {0.3, -0.5, 0.8};
  const double l = std::sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
  for (double& v : ax) v /= l;
  double R[3][3];  // Rodrigues
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R[i][j] = (i == j ? c : 0.0) + (1 - c) * ax[i] * ax[j];
  R[0][1] -= s * ax[2], R[0][2] += s * ax[1], R[1][0] += s * ax[2];
  R[1][2] -= s * ax[0], R[2][0] -= s * ax[1], R[2][1] += s * ax[0];
  const double I[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  PointCloud a = rotated_cube(n, seed, I);
  PointCloud b = rotated_cube(n, seed, R);
  DenoiseParams p = reference_params();
  p.search = search;
  p.radius = 0.2;  // fixed: the estimate's sample counts differ at float level after rotation
  // A search of 8 cells of 0.5 (8 cells each way, octree level 3) covers the whole cloud.
  if (search >= 8) p.cell_scale = 2.5;
  denoise(a, p);
  denoise(b, p);
  std::vector<double> d;
  double ss = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    double e = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double ex =
          R[k][0] * a.absolute(i, 0) + R[k][1] * a.absolute(i, 1) + R[k][2] * a.absolute(i, 2);
      e += (b.absolute(i, k) - ex) * (b.absolute(i, k) - ex);
    }
    ss += e;
    d.push_back(std::sqrt(e));
  }
  std::sort(d.begin(), d.end());
  *radius = p.radius;
  return {std::sqrt(ss / static_cast<double>(n)), d.back(), d[d.size() * 99 / 100]};
}

TEST(PipelineInvariants, ArbitraryRotationChangesOnlyTheCandidateSets) {
  const std::uint64_t seed = 404;
  double r = 0.0;
  // 1. Candidate block covering the whole cloud (8 cells each way, octree level 3): candidate
  //    sets are rotation invariant, so the output must rotate to float rounding (balls are the
  //    same sets barring exact-r ties, which a random cloud does not have).
  //    Measured: 99% within 7.0e-5 r (2.2e-6 r on the power-of-two grid of the box: another
  //    summation order inside the balls); max 1.2e-3 r (a few points whose quadrant rule or
  //    degenerate-frame test is a near-tie, decided differently after rounding).
  const RotationDiff whole = arbitrary_rotation_diff(3000, seed, 8, &r);
  EXPECT_LT(whole.q99, 2e-4 * r) << "seed " << seed;
  EXPECT_LT(whole.max, 0.01 * r) << "seed " << seed;
  // 2. The 27-cell block: the candidate sets now depend on the grid's orientation. Measured
  //    on this cloud (noise 0.01 = 0.05 r): RMS 0.016 r, 99% 0.049 r, max 0.085 r; the bounds
  //    are about twice that.
  const RotationDiff local = arbitrary_rotation_diff(3000, seed, 1, &r);
  std::printf("arbitrary rotation, whole-cloud candidates: rms %.3g r, 99%% %.3g r, max %.3g r\n",
              whole.rms / r, whole.q99 / r, whole.max / r);
  std::printf("arbitrary rotation, 27-cell candidates:     rms %.3g r, 99%% %.3g r, max %.3g r\n",
              local.rms / r, local.q99 / r, local.max / r);
  EXPECT_LT(local.rms, 0.03 * r) << "seed " << seed;
  EXPECT_LT(local.max, 0.17 * r) << "seed " << seed;
  EXPECT_GT(local.rms, whole.rms);  // the candidate sets are what changes the output
}

TEST(PipelineInvariants, CountOrderPropertiesAndInvalidPointsPreserved) {
  const std::uint64_t seed = 505;
  std::vector<double> x, y, z;
  noisy_cube(6000, 0.01, seed, x, y, z);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  x[10] = nan;
  y[20] = inf;
  z[30] = -inf;
  PointCloud c = make_cloud(x, y, z);
  Attribute label{"label", ScalarType::Int32, {}};
  Attribute red{"red", ScalarType::UInt8, {}};
  label.bytes.resize(c.size() * 4);
  red.bytes.resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    label.set(i, static_cast<double>(i) * 7.0 - 1000.0);
    red.set(i, static_cast<double>(i % 256));
  }
  c.attributes = {label, red};
  const PointCloud in = c;
  DenoiseReport rep = denoise(c, reference_params());
  ASSERT_EQ(c.size(), in.size());
  EXPECT_EQ(rep.invalid, 3u);
  EXPECT_EQ(rep.points, in.size());
  ASSERT_EQ(c.attributes.size(), 2u);
  for (std::size_t a = 0; a < 2; ++a) {
    EXPECT_EQ(c.attributes[a].name, in.attributes[a].name);
    EXPECT_EQ(c.attributes[a].bytes, in.attributes[a].bytes);
  }
  for (std::size_t i : {std::size_t{10}, std::size_t{20}, std::size_t{30}}) {
    EXPECT_EQ(std::memcmp(&c.x[i], &in.x[i], 4), 0);  // bit for bit, NaN included
    EXPECT_EQ(std::memcmp(&c.y[i], &in.y[i], 4), 0);
    EXPECT_EQ(std::memcmp(&c.z[i], &in.z[i], 4), 0);
  }
  double moved_max = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!in.valid(i)) continue;
    ASSERT_TRUE(std::isfinite(c.x[i]) && std::isfinite(c.y[i]) && std::isfinite(c.z[i])) << i;
    const double d = std::hypot(c.x[i] - in.x[i], c.y[i] - in.y[i], c.z[i] - in.z[i]);
    moved_max = std::max(moved_max, d);
  }
  // Order preserved: each point stays near its own input (noise 0.01, radius ~0.14).
  EXPECT_LT(moved_max, rep.radius) << "seed " << seed;
  EXPECT_GT(moved_max, 0.0);
}

TEST(PipelineInvariants, DumpFieldsAreAddedPerPoint) {
  std::vector<double> x, y, z;
  noisy_cube(4000, 0.01, 606, x, y, z);
  PointCloud c = make_cloud(x, y, z);
  DumpFields dump;
  dump.smooth = dump.height = dump.normal = dump.tangent = dump.descriptor = true;
  dump.weight_sum = dump.candidates = true;
  DenoiseParams p = reference_params();
  p.grid = 3;
  const PointCloud in = c;
  denoise(c, p, dump);
  for (const char* name :
       {"smooth_x", "smooth_y", "smooth_z", "v_x", "v_y", "v_z", "n_x", "n_y", "n_z", "t1_x",
        "t1_y", "t1_z", "desc_0", "desc_8", "weight_sum", "candidate_count"})
    ASSERT_NE(c.find(name), nullptr) << name;
  EXPECT_EQ(c.find("desc_9"), nullptr);
  for (std::size_t i = 0; i < c.size(); ++i) {
    // p = p_S + V, per point, in input order.
    for (int ax = 0; ax < 3; ++ax) {
      const char* s[3] = {"smooth_x", "smooth_y", "smooth_z"};
      const char* v[3] = {"v_x", "v_y", "v_z"};
      EXPECT_NEAR(c.find(s[ax])->get(i) + c.find(v[ax])->get(i), in.absolute(i, ax), 1e-5);
    }
    const double n2 = std::pow(c.find("n_x")->get(i), 2) + std::pow(c.find("n_y")->get(i), 2) +
                      std::pow(c.find("n_z")->get(i), 2);
    EXPECT_NEAR(n2, 1.0, 1e-5);
    EXPECT_GE(c.find("weight_sum")->get(i), 1.0 - 1e-6);  // self weight 1
    EXPECT_GE(c.find("candidate_count")->get(i), c.find("weight_sum")->get(i) - 1e-3);
  }
}

TEST(PipelineInvariants, CancelThrowsAndLeavesTheCloudUnchanged) {
  std::vector<double> x, y, z;
  noisy_cube(3000, 0.01, 707, x, y, z);
  PointCloud c = make_cloud(x, y, z);
  const PointCloud in = c;
  std::vector<std::string> seen;
  DenoiseParams p = reference_params();
  p.progress = [&](const std::string& stage, double f) {
    seen.push_back(stage);
    EXPECT_GE(f, 0.0);
    EXPECT_LE(f, 1.0);
    return stage != "descriptors";
  };
  EXPECT_THROW(denoise(c, p), Cancelled);
  EXPECT_EQ(c.x, in.x);
  EXPECT_EQ(c.z, in.z);
  EXPECT_NE(std::find(seen.begin(), seen.end(), "mcm"), seen.end());
}

TEST(PipelineInvariants, BadParametersAreUsageErrors) {
  std::vector<double> x, y, z;
  noisy_cube(500, 0.01, 808, x, y, z);
  PointCloud c = make_cloud(x, y, z);
  DenoiseParams p = reference_params();
  p.grid = 1;
  EXPECT_THROW(denoise(c, p), UsageError);
  p = reference_params();
  p.orientation = NormalOrientation::InputNormals;  // no nx, ny, nz in this cloud
  EXPECT_THROW(denoise(c, p), UsageError);
  p = reference_params();
  p.sigma = -1.0;
  EXPECT_THROW(denoise(c, p), UsageError);
  for (double scale : {0.99, 8.5, std::nan("")}) {  // cells smaller than the ball, or absurd
    p = reference_params();
    p.cell_scale = scale;
    EXPECT_THROW(denoise(c, p), UsageError) << "cell_scale " << scale;
  }
  // The parameters where 0 means "automatic" or "fall back": negative or NaN is refused.
  for (auto [field, name] :
       {std::pair{&DenoiseParams::sigma_scale_last, "sigma_scale_last"},
        std::pair{&DenoiseParams::sigma_scale_bilateral, "sigma_scale_bilateral"},
        std::pair{&DenoiseParams::sigma_scale_single, "sigma_scale_single"},
        std::pair{&DenoiseParams::base_sigma_n, "base_sigma_n"},
        std::pair{&DenoiseParams::noisy_extra_pass, "noisy_extra_pass"}})
    for (double v : {-1e-3, -0.1, std::nan("")}) {
      p = reference_params();
      p.*field = v;
      EXPECT_THROW(denoise(c, p), UsageError) << name << " " << v;
    }
  EXPECT_THROW(similarity_to(c, c.size(), reference_params()), UsageError);
}

// A noisy 3000-point cube (noise 0.01, fixed seed) and denoise runs of it, one per value of one
// parameter, appended in order: their reports and outputs.
struct Sweep {
  std::uint64_t seed;
  std::vector<double> x, y, z;
  std::vector<DenoiseReport> rep;
  std::vector<PointCloud> out;

  explicit Sweep(std::uint64_t s) : seed(s) { noisy_cube(3000, 0.01, s, x, y, z); }
  void run(DenoiseParams p, std::initializer_list<double> values, double DenoiseParams::*field) {
    for (double v : values) {
      p.*field = v;
      PointCloud c = make_cloud(x, y, z);
      rep.push_back(denoise(c, p));
      out.push_back(std::move(c));
    }
  }
  // Runs i and j: the same sigma and output, bit for bit.
  void expect_same_run(std::size_t i, std::size_t j) const {
    EXPECT_EQ(rep[j].sigma, rep[i].sigma) << "seed " << seed;
    EXPECT_EQ(out[j].x, out[i].x) << "seed " << seed;
  }
  // Run j's automatic sigma is `ratio` x run i's (float32 rounding of the stored sigma), and
  // its output differs.
  void expect_sigma_ratio(std::size_t i, std::size_t j, double ratio) const {
    ASSERT_GT(rep[i].sigma, 0.0) << "seed " << seed;
    EXPECT_NEAR(rep[j].sigma / rep[i].sigma, ratio, 1e-6) << "seed " << seed;
    EXPECT_NE(out[j].x, out[i].x) << "seed " << seed;
  }
};

TEST(PipelineInvariants, SigmaScaleLastSetsOnlyTheLastPassSigma) {
  // Two passes: the first pass is the same whatever sigma_scale_last is, so the last pass sees
  // the same cloud and its automatic sigma scales with sigma_scale_last / sigma_scale.
  Sweep s(812);
  DenoiseParams p = reference_params();
  p.passes = 2;
  p.mcm_stop = 0.0;  // the sigma_scale_stopped branch is not under test here
  // Nor the switch to the bilateral base: on this coarse cube (r is 14 % of the side, noise 4 %
  // of r) the MCM base rounds the shape by more than 1.25 x the noise.
  p.mcm_collapse = 0.0;
  p.output_collapse = 0.0;
  p.sigma_scale = 0.5;
  s.run(p, {0.0, 0.5, 0.25}, &DenoiseParams::sigma_scale_last);
  // 0 means sigma_scale: the same run, bit for bit. Half the factor, half the last pass's sigma.
  s.expect_same_run(0, 1);
  s.expect_sigma_ratio(0, 2, 0.5);
  // One pass: the last-pass factor does not apply (the only pass sees the noisy input).
  p.passes = 1;
  s.run(p, {0.0, 0.25}, &DenoiseParams::sigma_scale_last);
  s.expect_same_run(3, 4);
}

TEST(PipelineInvariants, SigmaScaleBilateralSetsOnlyTheBilateralBasePassSigma) {
  // One pass, so the last-pass factor does not apply (nor, at 0, the one-pass factor). On the
  // bilateral base the automatic sigma scales with sigma_scale_bilateral (0 = sigma_scale); on
  // the MCM base it does not move.
  DenoiseParams p = reference_params();
  p.sigma_scale = 0.5;
  p.sigma_scale_single = 0.0;
  for (SmoothBase base : {SmoothBase::Bilateral, SmoothBase::Mcm}) {
    p.base = base;
    Sweep s(813);
    s.run(p, {0.0, 0.25}, &DenoiseParams::sigma_scale_bilateral);
    SCOPED_TRACE(base == SmoothBase::Bilateral ? "bilateral base" : "MCM base");
    if (base == SmoothBase::Bilateral)
      s.expect_sigma_ratio(0, 1, 0.5);  // half the factor, half the sigma
    else
      s.expect_same_run(0, 1);
  }
}

TEST(PipelineInvariants, SigmaScaleSingleSetsOnlyAOnePassRunsSigma) {
  // One pass: the automatic sigma scales with sigma_scale_single (0 = sigma_scale). Two
  // passes: it does not apply at all, bit for bit.
  Sweep s(815);
  DenoiseParams p = reference_params();
  p.mcm_stop = 0.0;  // the sigma_scale_stopped branch is not under test here
  // Nor the switch to the bilateral base: on this coarse cube (r is 14 % of the side, noise 4 %
  // of r) the MCM base rounds the shape by more than 1.25 x the noise.
  p.mcm_collapse = 0.0;
  p.output_collapse = 0.0;
  p.sigma_scale = 0.5;
  s.run(p, {0.0, 0.25}, &DenoiseParams::sigma_scale_single);
  s.expect_sigma_ratio(0, 1, 0.5);
  p.passes = 2;
  s.run(p, {0.0, 0.25}, &DenoiseParams::sigma_scale_single);
  s.expect_same_run(2, 3);
}

TEST(PipelineInvariants, GivenBaseSigmaNReplacesTheEstimate) {
  // A given bilateral-base width is used as it is: the estimate's factor no longer matters, and
  // a different width gives a different base.
  Sweep s(814);
  DenoiseParams p = reference_params();
  p.base = SmoothBase::Bilateral;
  p.base_sigma_n = 0.02;
  s.run(p, {1.0, 3.0}, &DenoiseParams::base_sigma_n_scale);
  s.expect_same_run(0, 1);
  EXPECT_EQ(s.out[1].z, s.out[0].z) << "seed " << s.seed;
  s.run(p, {0.01}, &DenoiseParams::base_sigma_n);
  EXPECT_NE(s.out[2].x, s.out[0].x) << "seed " << s.seed;
  // 0 = the estimate, which is not 0.02 here.
  s.run(p, {0.0}, &DenoiseParams::base_sigma_n);
  EXPECT_NE(s.out[3].x, s.out[0].x) << "seed " << s.seed;
}

TEST(PipelineInvariants, AutomaticCellScaleWidensTheBlockOnCloudsSpanningManyBalls) {
  // cell_scale 0: 1.6 radii once the bounding-box diagonal spans 50 radii, else 1.2, and the
  // run is then the same, bit for bit, as with that scale given.
  std::vector<double> x, y, z;
  noisy_cube(4000, 0.01, 816, x, y, z);  // [-1, 1]^3: diagonal about 3.46
  double d2 = 0.0;
  for (const auto* c : {&x, &y, &z}) {
    const auto mm = std::minmax_element(c->begin(), c->end());
    d2 += (*mm.second - *mm.first) * (*mm.second - *mm.first);
  }
  const double diagonal = std::sqrt(d2);
  DenoiseParams p = reference_params();
  p.mcm_iterations = 2;
  for (const double span : {58.0, 48.0, 12.0}) {  // radii across the diagonal
    const double r = diagonal / span;
    p.radius = r;
    const double want = span >= 50.0 ? 1.6 : 1.2;
    p.cell_scale = 0.0;
    PointCloud a = make_cloud(x, y, z), b = make_cloud(x, y, z);
    const DenoiseReport ra = simfilter::smooth(a, p);
    p.cell_scale = want;
    const DenoiseReport rb = simfilter::smooth(b, p);
    EXPECT_EQ(ra.cell_scale, want) << "radius " << r;
    EXPECT_EQ(rb.cell_scale, want) << "radius " << r;
    EXPECT_EQ(a.x, b.x) << "radius " << r;
    EXPECT_EQ(a.z, b.z) << "radius " << r;
  }
}

TEST(PipelineInvariants, CellScaleSetsTheOctreeEdgeNotTheBalls) {
  // The octree cell edge is cell_scale x r: with search 1 a larger scale widens the candidate
  // block (more candidates per point), while the balls (MCM alone) do not depend on it beyond
  // the summation order.
  std::vector<double> x, y, z;
  noisy_cube(4000, 0.01, 810, x, y, z);
  DenoiseParams p = reference_params();
  p.radius = 0.15;
  p.search = 1;
  p.passes = 1;
  std::uint64_t total[2] = {0, 0};
  std::vector<PointCloud> smooth;
  for (int k = 0; k < 2; ++k) {
    p.cell_scale = k == 0 ? 1.0 : 2.0;
    PointCloud c = make_cloud(x, y, z);
    DumpFields dump;
    dump.candidates = true;
    const DenoiseReport rep = denoise(c, p, dump);
    EXPECT_GE(rep.octree_level, 1) << "cell_scale " << p.cell_scale;
    const Attribute* nc = c.find("candidate_count");
    ASSERT_NE(nc, nullptr);
    for (std::size_t i = 0; i < c.size(); ++i) total[k] += static_cast<std::uint64_t>(nc->get(i));
    PointCloud s = make_cloud(x, y, z);
    simfilter::smooth(s, p);
    smooth.push_back(std::move(s));
  }
  // Block edge 3 x 2r against 3 x r: about 4x the candidates on a surface (at least 2.5x).
  EXPECT_GT(static_cast<double>(total[1]), 2.5 * static_cast<double>(total[0]))
      << total[0] << " vs " << total[1];
  double worst = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i)
    for (int a = 0; a < 3; ++a)
      worst = std::max(worst, std::fabs(smooth[0].absolute(i, a) - smooth[1].absolute(i, a)));
  // Same balls, other summation order: float rounding amplified by 8 MCM steps.
  EXPECT_LT(worst, 1e-4 * p.radius);
}

TEST(PipelineInvariants, AutoOrientationFollowsInputNormals) {
  // A noisy sphere whose file normals point inwards: Auto must follow them; AwayFromCentroid
  // must point outwards.
  const std::uint64_t seed = 909;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> x, y, z;
  std::vector<float> nx, ny, nz;
  for (int i = 0; i < 5000; ++i) {
    double p[3] = {g(rng), g(rng), g(rng)};
    const double l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    for (double& v : p) v /= l;
    x.push_back(p[0] + 0.003 * g(rng));
    y.push_back(p[1] + 0.003 * g(rng));
    z.push_back(p[2] + 0.003 * g(rng));
    nx.push_back(static_cast<float>(-p[0]));
    ny.push_back(static_cast<float>(-p[1]));
    nz.push_back(static_cast<float>(-p[2]));
  }
  PointCloud c = make_cloud(x, y, z);
  for (auto [name, v] : {std::pair{"nx", &nx}, std::pair{"ny", &ny}, std::pair{"nz", &nz}}) {
    Attribute a{name, ScalarType::Float32, {}};
    a.bytes.resize(v->size() * 4);
    std::memcpy(a.bytes.data(), v->data(), a.bytes.size());
    c.attributes.push_back(a);
  }
  DumpFields dump;
  dump.normal = true;
  for (NormalOrientation o : {NormalOrientation::Auto, NormalOrientation::AwayFromCentroid}) {
    PointCloud d = c;
    DenoiseParams p = reference_params();
    p.orientation = o;
    denoise(d, p, dump);
    const double sign = o == NormalOrientation::Auto ? 1.0 : -1.0;
    for (std::size_t i = 0; i < d.size(); ++i) {
      const double dot = d.find("n_x")->get(i) * nx[i] + d.find("n_y")->get(i) * ny[i] +
                         d.find("n_z")->get(i) * nz[i];
      ASSERT_GT(sign * dot, 0.9) << "seed " << seed << " point " << i;
    }
    EXPECT_EQ(d.find("nx")->bytes, c.find("nx")->bytes);  // the input normals pass through
  }
}

// Displacements, in units of r, between the MCM smooth base (smooth(), the defaults' 8 steps) of
// a cloud and that of the same cloud with every coordinate moved by Gaussian noise of 2e-6 r
// (about the first-pass difference of two backends whose exp() rounds differently), sorted.
std::vector<double> output_change_under_jitter(const PointCloud& in, double taper, float r,
                                               std::uint32_t seed) {
  DenoiseParams p;
  p.backend = Backend::Reference;
  p.radius = r;
  p.mcm_taper = taper;
  PointCloud a = in, b = in;
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.f, 2e-6f * r);
  for (std::size_t i = 0; i < b.size(); ++i) {
    b.x[i] += g(rng);
    b.y[i] += g(rng);
    b.z[i] += g(rng);
  }
  smooth(a, p);
  smooth(b, p);
  std::vector<double> e;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double dx = a.x[i] - static_cast<double>(b.x[i]),
                 dy = a.y[i] - static_cast<double>(b.y[i]),
                 dz = a.z[i] - static_cast<double>(b.z[i]);
    e.push_back(std::sqrt(dx * dx + dy * dy + dz * dz) / r);
  }
  std::sort(e.begin(), e.end());
  return e;
}

// The MCM ball-boundary taper (DenoiseParams::mcm_taper) makes MCM continuous in its input: a
// neighbour on a ball's boundary enters with weight 0, so a rounding-sized jitter moves the
// smooth base by about as much. Without it, the steps amplify the jitter wherever a neighbour
// crosses a ball boundary (fandisk's edges). (The frames of noise-free flat parts have a sign
// that rounding decides, so the whole filter is not continuous there; see RESULTS_opencl.md.)
TEST(PipelineInvariants, McmTaperKeepsTheSmoothBaseContinuousInTheInput) {
  const std::string rel = "boulch-pcpnet-shapes/fandisk100k.xyz";
  if (!simfilter_test::has_data(rel)) {
    if (simfilter_test::in_ci()) FAIL() << "CI=true but " << rel << " is missing";
    GTEST_SKIP() << rel << " missing";
  }
  const PointCloud full = read_cloud(simfilter_test::data_file(rel));
  std::vector<double> x, y, z;
  for (std::size_t i = 0; i < full.size(); i += 5) {  // 20k points keep the test a few seconds
    x.push_back(full.absolute(i, 0));
    y.push_back(full.absolute(i, 1));
    z.push_back(full.absolute(i, 2));
  }
  const PointCloud in = make_cloud(x, y, z);
  const float r = estimate_radius(in.x.data(), in.y.data(), in.z.data(), in.size(), 30);
  const std::uint32_t seed = 11;
  const std::vector<double> tapered = output_change_under_jitter(in, 0.05, r, seed);
  const std::vector<double> uniform = output_change_under_jitter(in, 0.0, r, seed);
  auto beyond = [](const std::vector<double>& e, double t) {
    return static_cast<std::size_t>(e.end() - std::upper_bound(e.begin(), e.end(), t));
  };
  const std::size_t n = in.size();
  std::printf(
      "jitter 2e-6 r: taper 0.05: %zu of %zu beyond 1e-4 r, max %.3g r; uniform ball: "
      "%zu beyond, max %.3g r\n",
      beyond(tapered, 1e-4), n, tapered.back(), beyond(uniform, 1e-4), uniform.back());
  EXPECT_LE(static_cast<double>(beyond(tapered, 1e-4)), 1e-3 * static_cast<double>(n))
      << "seed " << seed;
  EXPECT_LE(tapered.back(), 1e-3) << "seed " << seed;
  EXPECT_GT(beyond(uniform, 1e-4), 10 * std::max<std::size_t>(beyond(tapered, 1e-4), 1))
      << "seed " << seed << ": the taper should matter on fandisk's edges";
}

double cube_rmse(const PointCloud& c) {
  double s = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double d =
        simfilter_test::cube_surface_distance(c.absolute(i, 0), c.absolute(i, 1), c.absolute(i, 2));
    s += d * d;
  }
  return std::sqrt(s / static_cast<double>(c.size()));
}

// The grown ball of DenoiseParams::neighbors_noisy, from the library's own public readings:
// the k = neighbors radius and the noise estimate there.
int expected_noisy_ball(const PointCloud& c, const DenoiseParams& p) {
  const float r = estimate_radius(c.x.data(), c.y.data(), c.z.data(), c.size(), p.neighbors,
                                  kRadiusSample, kRadiusSeed, p.threads);
  Octree tree;
  tree.build(c.x.data(), c.y.data(), c.z.data(), c.size(), r, p.threads);
  const double g = estimate_noise(tree, r, p.threads) / r / p.noisy_ball_pivot;
  const double k = p.neighbors * g * g;
  return k > p.neighbors ? static_cast<int>(std::lround(std::min<double>(k, p.neighbors_noisy)))
                         : p.neighbors;
}

TEST(PipelineInvariants, NoisyBallGrowsWithTheNoiseAndIsKeptOnTheMcmBase) {
  // 30,000 points of the cube with noise 0.04 (about 0.4 of the k = 30 radius): the ball grows,
  // the run stays on the MCM base, and the larger ball lowers the error, as on the bench's
  // dense shapes (bench/quality, "The ball size"; sparser or noisier cubes leave the MCM base
  // at the larger ball and are covered below).
  const std::uint64_t seed = 1207;
  std::vector<double> x, y, z;
  noisy_cube(30000, 0.04, seed, x, y, z);
  DenoiseParams p;
  p.backend = Backend::Reference;
  p.neighbors_noisy = 45;
  PointCloud grown = make_cloud(x, y, z), plain = make_cloud(x, y, z);
  const int want = expected_noisy_ball(grown, p);
  ASSERT_GT(want, p.neighbors) << "seed " << seed;
  const DenoiseReport rg = simfilter::denoise(grown, p);
  EXPECT_EQ(rg.neighbors, want) << "seed " << seed;
  EXPECT_EQ(rg.neighbors_tried, 0) << "seed " << seed;
  EXPECT_EQ(rg.base, "mcm") << "seed " << seed;
  EXPECT_EQ(rg.radius, estimate_radius(plain.x.data(), plain.y.data(), plain.z.data(), plain.size(),
                                       want, kRadiusSample, kRadiusSeed, p.threads));
  p.neighbors_noisy = 0;
  const DenoiseReport rp = simfilter::denoise(plain, p);
  EXPECT_EQ(rp.neighbors, 30);
  const double eg = cube_rmse(grown), ep = cube_rmse(plain);
  EXPECT_LT(eg, 0.95 * ep) << "seed " << seed << ": grown " << eg << " against " << ep;
}

TEST(PipelineInvariants, NoisyBallLeftWhenItsRunLeavesTheMcmBaseOrCannotGrow) {
  const std::uint64_t seed = 1207;
  std::vector<double> x, y, z;
  noisy_cube(6000, 0.08, seed, x, y, z);
  DenoiseParams p;
  p.backend = Backend::Reference;
  p.passes = 1;
  auto same_as_plain = [&](DenoiseParams q, const char* what) {
    PointCloud a = make_cloud(x, y, z), b = make_cloud(x, y, z);
    q.neighbors_noisy = 45;
    const DenoiseReport ra = simfilter::denoise(a, q);
    q.neighbors_noisy = 0;
    simfilter::denoise(b, q);
    EXPECT_EQ(a.x, b.x) << what;
    EXPECT_EQ(a.y, b.y) << what;
    EXPECT_EQ(a.z, b.z) << what;
    return ra;
  };
  // The bilateral base: the grown ball's run is given up, the cloud untouched by it, and the
  // run at 30 is the plain one, bit for bit.
  DenoiseParams bil = p;
  bil.base = SmoothBase::Bilateral;
  PointCloud probe = make_cloud(x, y, z);
  bil.neighbors_noisy = 45;
  const int want = expected_noisy_ball(probe, bil);
  ASSERT_GT(want, 30);
  const DenoiseReport rb = same_as_plain(bil, "bilateral base");
  EXPECT_EQ(rb.neighbors, 30);
  EXPECT_EQ(rb.neighbors_tried, want);
  ASSERT_GE(rb.stages.size(), 2u);
  EXPECT_EQ(rb.stages[0].name, "noisy ball");
  EXPECT_EQ(rb.stages[1].name, "grown ball trial");
  // The progress of a trial given up and of the run after it only goes forward, to 1.
  std::vector<double> seen;
  bil.progress = [&](const std::string&, double f) {
    seen.push_back(f);
    return true;
  };
  PointCloud watched = make_cloud(x, y, z);
  simfilter::denoise(watched, bil);
  ASSERT_FALSE(seen.empty());
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_EQ(seen.back(), 1.0);
  // A given radius: nothing grows.
  DenoiseParams given = p;
  given.radius = 0.3;
  const DenoiseReport rr = same_as_plain(given, "radius given");
  EXPECT_EQ(rr.neighbors, 0);
  EXPECT_EQ(rr.neighbors_tried, 0);
  // Low noise (0.005, about 0.02 of the radius): the ball stays at 30.
  x.clear(), y.clear(), z.clear();
  noisy_cube(6000, 0.005, seed, x, y, z);
  const DenoiseReport rl = same_as_plain(p, "low noise");
  EXPECT_EQ(rl.neighbors, 30);
  EXPECT_EQ(rl.neighbors_tried, 0);
}

}  // namespace
