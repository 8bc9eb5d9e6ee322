// test_opencl_stages.cpp: every OpenCL stage against the scalar reference, both given the same
// (reference) inputs, on a noisy cube, a noisy cylinder and two real scans.
//
// Why the tolerances are what they are: the kernels evaluate the reference's formulas with the
// same float32 operations in the same order (shared sf_geom.h / sf_morton.h, FP_CONTRACT OFF,
// correctly rounded / and sqrt, and exp() as sf_exp from + - * only), so every stage is
// expected bit-identical on PoCL. The per-point tolerances below allow for a device whose
// rounding of / and sqrt differs by one ulp: the error of an eigenvector is then about (matrix
// rounding) / (eigen-gap), so each point's tolerance comes from the reference's own
// conditioning, and points whose conditioning makes the result unstable (eigen-gap,
// orientation-rule margin or frame-gap threshold within rounding) are not compared but counted,
// and that count must stay small. The descriptor, similarity and bilateral tolerances allow
// for a device exp() as inexact as OpenCL's own (3 ulp), for devices where ldexp / floor or the
// polynomial's roundings were to differ.
#include <cfloat>
#include <chrono>
#include <cstdio>
#include <map>

#include "test_opencl_support.hpp"

namespace {

using namespace ocl_test;
using simfilter::Octree;

// Matrix rounding of a ball covariance relative to its largest eigenvalue: a sum of ~30 terms
// of 3 roundings each plus the Jacobi sweeps; 64 eps bounds it with a margin.
constexpr double kCovRounding = 64.0 * FLT_EPSILON;
// A point is ill-conditioned when its tolerance would exceed this (the result then depends on
// rounding rather than on the data): relative eigen-gap below kCovRounding / 1e-2.
constexpr double kMaxUnitTolerance = 1e-2;
// Relative margin of the orientation rule (quadrant deviations) below which a flip can go either
// way under the descriptor's rounding.
constexpr double kFlipMargin = 1e-4;
// exp(): were a device not to reproduce sf_exp bit for bit, allow the difference that OpenCL's
// exp (3 ulp) and the host's expf (1 ulp) could have: 4 ulp. A weighted mean of values
// bounded by H then moves by at most 2 x 4 ulp x H, the final division adds 1 ulp: 16 eps H.
constexpr double kExpRounding = 16.0 * FLT_EPSILON;
// Excluded (ill-conditioned) points may be at most this fraction of a cloud. Ambiguous
// orientations are not counted here: noise-free flat parts (fandisk) have exactly symmetric
// descriptors, and those are still checked, against either orientation.
constexpr double kMaxExcludedFraction = 2e-3;

// One float ulp at the magnitude of v.
double ulp_of(double v) {
  const float a = static_cast<float>(std::fabs(v));
  return static_cast<double>(std::nextafter(a, FLT_MAX)) - a;
}

// Conditioning of the reference's plane fit at p: eigenvalues of the ball covariance (as the
// reference computes it).
sf_eig3 ball_covariance(const Octree& tree, float x, float y, float z, float r, std::size_t* k) {
  std::vector<std::uint32_t> ball;
  tree.ball(x, y, z, r, ball);
  *k = ball.size();
  const sf_vec3 p = sf_v3(x, y, z);
  sf_vec3 sum = sf_v3(0, 0, 0);
  for (auto q : ball)
    sum = sf_add(sum, sf_sub(sf_v3(tree.sorted_x()[q], tree.sorted_y()[q], tree.sorted_z()[q]), p));
  const float inv = 1.0f / static_cast<float>(ball.size());
  const sf_vec3 m = sf_scale(sum, inv);
  sf_sym3 M = sf_sym3_zero();
  for (auto q : ball)
    M = sf_sym3_add_outer(
        M, sf_sub(sf_sub(sf_v3(tree.sorted_x()[q], tree.sorted_y()[q], tree.sorted_z()[q]), p), m));
  return sf_eig_sym3(sf_sym3_scale(M, inv));
}

struct Dataset {
  std::string name;
  Cloud cloud;
  bool available = true;
};

Dataset make_dataset(const std::string& name) {
  Dataset d;
  d.name = name;
  // Noise 0.5% of the bounding-box diagonal, as ALGORITHM.md section 8 measured.
  if (name == "cube")
    d.cloud = noisy_cube(15000, 0.005f * 1.7320508f, 7);
  else if (name == "cylinder")
    d.cloud = noisy_cylinder(15000, 0.005f * 1.5f, 11);
  else {
    const std::string rel = name == "fandisk" ? "boulch-pcpnet-shapes/fandisk100k.xyz"
                                              : "stanford-bunny-scans/bun000.ply";
    d.available = simfilter_test::has_data(rel);
    // Every 5th / 2nd point: about 20k points keep each test a few seconds.
    if (d.available) d.cloud = load_ascii(rel, name == "fandisk" ? 5 : 2);
  }
  return d;
}

// One trace per dataset for the whole binary.
const PipelineTrace& trace_for(const Dataset& d) {
  static std::map<std::string, PipelineTrace> cache;
  auto it = cache.find(d.name);
  if (it != cache.end()) return it->second;
  auto ref = simfilter::pipeline::make_reference_backend();
  auto ocl = simfilter::pipeline::make_opencl_backend(shared_context());
  return cache.emplace(d.name, trace_pipeline(d.cloud, *ref, *ocl, 2, 4, false)).first->second;
}

class Stages : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    OCL_REQUIRE_DEVICE();
    data_ = make_dataset(GetParam());
    if (!data_.available) {
      if (simfilter_test::in_ci()) FAIL() << "CI=true but data file missing for " << GetParam();
      GTEST_SKIP() << "data file missing for " << GetParam();
    }
    ASSERT_GT(data_.cloud.size(), 1000u);
    t_ = &trace_for(data_);
  }
  // One check per stage; the tests below group them so that each test process computes its
  // dataset's trace once (ctest runs every test in a process of its own).
  void McmStepsMatchReference();
  void NormalsMatchReference();
  void FramesMatchReference();
  void ShepardDescriptorsMatchReference();
  void RbfSolveDescriptorsMatchReference();
  void SimilarityMatchesReference();
  void SelfWeightSimilarityMatchesReference();
  void BilateralStepMatchesReference();
  Dataset data_;
  const PipelineTrace* t_ = nullptr;
};

void expect_same_flags(const StageOutputs& s, const std::string& stage) {
  std::size_t diff = 0;
  for (std::size_t k = 0; k < s.ref.n; ++k) diff += s.ref.flags[k] != s.ocl.flags[k];
  EXPECT_EQ(diff, 0u) << stage << ": flags (isolated / degenerate) differ";
}

void expect_few_excluded(std::size_t excluded, std::size_t n, const std::string& what) {
  std::printf("  %s: %zu of %zu points ill-conditioned, not compared\n", what.c_str(), excluded, n);
  EXPECT_LE(static_cast<double>(excluded), kMaxExcludedFraction * static_cast<double>(n)) << what;
}

// Accumulates one stage's comparison: errors of the compared points, the count excluded as
// ill-conditioned, and the count beyond their tolerance.
struct Comparison {
  explicit Comparison(std::string w) : what(std::move(w)) {}
  std::string what;
  std::vector<double> err;
  std::size_t excluded = 0, failed = 0, n = 0;
  std::string first_failure;

  void add(std::size_t k, double e, double tol) {
    err.push_back(e);
    if (e > tol) {
      if (!failed)
        first_failure = "point " + std::to_string(k) + ": error " + std::to_string(e) +
                        " > tolerance " + std::to_string(tol);
      ++failed;
    }
  }
  void exclude() { ++excluded; }
  void finish() {
    const ErrorStats st = error_stats(err);
    std::printf("  %s\n", describe(what, st).c_str());
    EXPECT_EQ(failed, 0u) << what << ": " << failed << " points beyond tolerance, first "
                          << first_failure;
    expect_few_excluded(excluded, n, what);
  }
};

// Tolerance of a unit eigenvector from a relative eigen-gap; < 0 when ill-conditioned.
double eigvec_tolerance(double gap_rel) {
  if (!(gap_rel > 0.0)) return -1.0;
  const double tol = kCovRounding / gap_rel;
  return tol > kMaxUnitTolerance ? -1.0 : tol;
}

void Stages::McmStepsMatchReference() {
  const float r = t_->radius;
  for (std::size_t it = 0; it < t_->mcm.size(); ++it) {
    const StageOutputs& s = t_->mcm[it];
    const Octree& tree = t_->mcm_tree[it];
    Comparison c{data_.cloud.name + " mcm step " + std::to_string(it) + " |dp|"};
    c.n = s.ref.n;
    expect_same_flags(s, c.what);
    for (std::size_t k = 0; k < s.ref.n; ++k) {
      const double e = dist3(s.ref.sx, s.ref.sy, s.ref.sz, s.ocl.sx, s.ocl.sy, s.ocl.sz, k);
      if (s.ref.flags[k] & SF_FLAG_ISOLATED_MCM) {  // copied unchanged: exact
        c.add(k, e, 0.0);
        continue;
      }
      std::size_t cnt = 0;
      const sf_eig3 eg = ball_covariance(tree, tree.sorted_x()[k], tree.sorted_y()[k],
                                         tree.sorted_z()[k], r, &cnt);
      const double tn = eigvec_tolerance((eg.val[1] - eg.val[0]) / std::max(eg.val[2], FLT_MIN));
      if (tn < 0) {
        c.exclude();
        continue;
      }
      // p' = p + <m, n> n, |m| <= r: |dp'| <= 2 r |dn| + 2 ulp of the coordinates.
      const double mag =
          std::max({std::fabs(s.ref.sx[k]), std::fabs(s.ref.sy[k]), std::fabs(s.ref.sz[k])});
      c.add(k, e, 2.0 * r * tn + 2.0 * ulp_of(mag));
    }
    c.finish();
  }
}

void Stages::NormalsMatchReference() {
  const StageOutputs& s = t_->normals;
  const Octree& tree = t_->smooth_tree;
  Comparison c{data_.cloud.name + " normals |dn|"};
  c.n = s.ref.n;
  expect_same_flags(s, c.what);
  const sf_vec3 o = sf_v3(t_->sp.orient_point[0], t_->sp.orient_point[1], t_->sp.orient_point[2]);
  for (std::size_t k = 0; k < s.ref.n; ++k) {
    const double e = dist3(s.ref.nx, s.ref.ny, s.ref.nz, s.ocl.nx, s.ocl.ny, s.ocl.nz, k);
    if (s.ref.flags[k] & SF_FLAG_ISOLATED) {
      c.add(k, e, 0.0);
      continue;
    }
    std::size_t cnt = 0;
    const sf_vec3 p = sf_v3(s.ref.sx[k], s.ref.sy[k], s.ref.sz[k]);
    const sf_eig3 eg = ball_covariance(tree, p.x, p.y, p.z, t_->radius, &cnt);
    const double tn = eigvec_tolerance((eg.val[1] - eg.val[0]) / std::max(eg.val[2], FLT_MIN));
    // The orientation sign is unstable where n is nearly orthogonal to p - centroid.
    const sf_vec3 ref = sf_sub(p, o);
    const double cosang = std::fabs(sf_dot(sf_v3(s.ref.nx[k], s.ref.ny[k], s.ref.nz[k]), ref)) /
                          std::max(sf_norm(ref), FLT_MIN);
    if (tn < 0 || cosang <= tn) {
      c.exclude();
      continue;
    }
    c.add(k, e, tn);
  }
  c.finish();
}

// Eigen-decomposition of the covariance of the neighbours' normals, as the frames stage forms it.
sf_eig3 normal_covariance(const Octree& tree, const Buffers& b, std::size_t k, float r) {
  std::vector<std::uint32_t> ball;
  tree.ball(b.sx[k], b.sy[k], b.sz[k], r, ball);
  const sf_vec3 nk = sf_v3(b.nx[k], b.ny[k], b.nz[k]);
  std::vector<sf_vec3> ns;
  sf_vec3 sum = sf_v3(0, 0, 0);
  for (auto q : ball) {
    if (b.flags[q] & SF_FLAG_ISOLATED) continue;
    sf_vec3 nq = sf_v3(b.nx[q], b.ny[q], b.nz[q]);
    if (sf_dot(nq, nk) < 0.f) nq = sf_scale(nq, -1.f);
    ns.push_back(nq);
    sum = sf_add(sum, nq);
  }
  const float inv = 1.0f / static_cast<float>(ns.size());
  const sf_vec3 m = sf_scale(sum, inv);
  sf_sym3 C = sf_sym3_zero();
  for (const auto& nq : ns) C = sf_sym3_add_outer(C, sf_sub(nq, m));
  return sf_eig_sym3(sf_sym3_scale(C, inv));
}

void Stages::FramesMatchReference() {
  const StageOutputs& s = t_->frames;
  Comparison c{data_.cloud.name + " frames |dt1|"};
  c.n = s.ref.n;
  expect_same_flags(s, c.what);
  std::size_t degenerate = 0;
  for (std::size_t k = 0; k < s.ref.n; ++k) {
    const double e = dist3(s.ref.t1x, s.ref.t1y, s.ref.t1z, s.ocl.t1x, s.ocl.t1y, s.ocl.t1z, k);
    const bool fallback = s.ref.flags[k] & (SF_FLAG_ISOLATED | SF_FLAG_DEGENERATE);
    degenerate += (s.ref.flags[k] & SF_FLAG_DEGENERATE) ? 1 : 0;
    const sf_eig3 eg = normal_covariance(t_->smooth_tree, t_->normals.ref, k, t_->radius);
    const double scale = std::max(static_cast<double>(eg.val[2]), static_cast<double>(FLT_MIN));
    // The degenerate test (gap < frame_gap) is unstable within the covariance's rounding.
    const double gap = static_cast<double>(eg.val[2]) - eg.val[1];
    if (!(s.ref.flags[k] & SF_FLAG_ISOLATED) &&
        std::fabs(gap - t_->sp.frame_gap) <= kCovRounding * scale) {
      c.exclude();
      continue;
    }
    if (fallback) {  // the fallback tangent is a function of n alone, identical inputs: exact
      c.add(k, e, 0.0);
      continue;
    }
    const double tt = eigvec_tolerance(gap / scale);
    if (tt < 0) {
      c.exclude();
      continue;
    }
    c.add(k, e, 2.0 * tt);  // normalising the projection at most doubles it (|proj| >= 1e-3)
  }
  std::printf("  %s: %zu degenerate frames (fallback tangent)\n", data_.cloud.name.c_str(),
              degenerate);
  c.finish();
}

// Is the orientation rule's decision within rounding? It compares the quadrant sums of squared
// deviations vk and vf (invariant under the 180-degree rotation, so the reference's output
// descriptor gives them); moving each node by at most tol moves each sum by at most
// 4 cnt tol (sqrt(v) + tol) (the deviation and the mean both move by tol).
bool flip_ambiguous(const float* d, int g, double tol) {
  const int h = g / 2, lo = (g - 1) / 2;
  double mk = 0, mf = 0, vk = 0, vf = 0;
  int cnt = 0;
  for (int j = h; j < g; ++j)
    for (int i = h; i < g; ++i) mk += d[SF_NODE(i, j, g)], ++cnt;
  for (int j = 0; j <= lo; ++j)
    for (int i = 0; i <= lo; ++i) mf += d[SF_NODE(i, j, g)];
  mk /= cnt;
  mf /= cnt;
  for (int j = h; j < g; ++j)
    for (int i = h; i < g; ++i) vk += (d[SF_NODE(i, j, g)] - mk) * (d[SF_NODE(i, j, g)] - mk);
  for (int j = 0; j <= lo; ++j)
    for (int i = 0; i <= lo; ++i) vf += (d[SF_NODE(i, j, g)] - mf) * (d[SF_NODE(i, j, g)] - mf);
  const double big = std::max(vk, vf);
  const double bound = 4.0 * cnt * tol * (std::sqrt(big) + tol);
  return std::fabs(vk - vf) <= 2.0 * bound || std::fabs(vk - vf) <= kFlipMargin * big;
}

// Largest |sample value| of point k's ball (the scale of its descriptor's rounding).
double sample_scale(const Octree& tree, const Buffers& b, std::size_t k, float r) {
  std::vector<std::uint32_t> ball;
  tree.ball(b.sx[k], b.sy[k], b.sz[k], r, ball);
  double h = 0;
  for (auto q : ball)
    h = std::max(h, std::fabs(static_cast<double>(b.vx[q]) * b.nx[k] +
                              static_cast<double>(b.vy[q]) * b.ny[k] +
                              static_cast<double>(b.vz[q]) * b.nz[k]));
  return h;
}

// Compares descriptor outputs; node_factor scales the exp() rounding into the node tolerance.
void compare_descriptors(const StageOutputs& s, const PipelineTrace& t, const std::string& name,
                         double node_factor) {
  const int g = t.sp.grid;
  const std::size_t gg = static_cast<std::size_t>(g * g);
  Comparison nodes{name + " descriptor nodes |dP|"}, frames{name + " oriented t1 |dt1|"};
  nodes.n = frames.n = s.ref.n;
  std::size_t ambiguous = 0, other_way = 0;
  for (std::size_t k = 0; k < s.ref.n; ++k) {
    const float* dr = &s.ref.desc[k * gg];
    const float* dc = &s.ocl.desc[k * gg];
    const double et = dist3(s.ref.t1x, s.ref.t1y, s.ref.t1z, s.ocl.t1x, s.ocl.t1y, s.ocl.t1z, k);
    if (s.ref.flags[k] & SF_FLAG_ISOLATED) {  // all nodes 0, frame untouched: exact
      for (std::size_t i = 0; i < gg; ++i) nodes.add(k, std::fabs(dr[i] - dc[i]), 0.0);
      frames.add(k, et, 0.0);
      continue;
    }
    const double tol = node_factor * kExpRounding * sample_scale(t.smooth_tree, s.ref, k, t.radius);
    double worst = 0, worst_rot = 0;
    for (std::size_t i = 0; i < gg; ++i) {
      worst = std::max(worst, std::fabs(static_cast<double>(dr[i]) - dc[i]));
      worst_rot = std::max(worst_rot, std::fabs(static_cast<double>(dr[gg - 1 - i]) - dc[i]));
    }
    if (flip_ambiguous(dr, g, tol)) {
      // Either orientation is a correct reading here: accept the other one (descriptor rotated
      // by 180 degrees and t1 negated) and count it.
      const double et_neg =
          std::sqrt(std::pow(static_cast<double>(s.ref.t1x[k]) + s.ocl.t1x[k], 2) +
                    std::pow(static_cast<double>(s.ref.t1y[k]) + s.ocl.t1y[k], 2) +
                    std::pow(static_cast<double>(s.ref.t1z[k]) + s.ocl.t1z[k], 2));
      ++ambiguous;
      if (worst <= tol && et == 0.0) {
        nodes.add(k, worst, tol);
        frames.add(k, et, 0.0);
      } else {
        ++other_way;
        nodes.add(k, worst_rot, tol);
        frames.add(k, et_neg, 0.0);
      }
      continue;
    }
    nodes.add(k, worst, tol);
    frames.add(k, et, 0.0);  // same frame in, same flip decision: t1 or -t1 exactly
  }
  std::printf("  %s: %zu ambiguous orientations (either accepted), %zu resolved the other way\n",
              name.c_str(), ambiguous, other_way);
  EXPECT_LE(static_cast<double>(other_way), kMaxExcludedFraction * s.ref.n);
  nodes.finish();
  frames.finish();
}

void Stages::ShepardDescriptorsMatchReference() {
  // Shepard nodes are weighted means of the samples: the kExpRounding bound as it stands.
  compare_descriptors(t_->descriptors, *t_, data_.cloud.name + " shepard", 1.0);
}

void Stages::RbfSolveDescriptorsMatchReference() {
  StageParams sp = t_->sp;
  sp.interpolation = simfilter::Interpolation::RbfSolve;
  PipelineTrace t = *t_;
  t.sp = sp;
  StageOutputs s{t_->frames.ref, t_->frames.ref};
  auto ref = simfilter::pipeline::make_reference_backend();
  auto ocl = simfilter::pipeline::make_opencl_backend(shared_context());
  ref->descriptors(t_->smooth_tree, sp, s.ref);
  ocl->descriptors(t_->smooth_tree, sp, s.ocl);
  // The solve amplifies the kernel matrix's exp() rounding by its condition number, at most
  // (m + ridge) / ridge (entries in [0, 1] plus the ridge on the diagonal, m samples).
  const double cond = (sp.rbf_samples + sp.rbf_ridge) / sp.rbf_ridge;
  compare_descriptors(s, t, data_.cloud.name + " rbf-solve", cond);
}

// The similarity stage's outputs of both backends, compared (what: the cloud and the setting).
void compare_similarity(const StageOutputs& s, const std::string& what) {
  expect_same_flags(s, what);
  std::size_t ncand_diff = 0;
  double vmax = 0, pmax = 0;
  for (std::size_t k = 0; k < s.ref.n; ++k) {
    ncand_diff += s.ref.ncand[k] != s.ocl.ncand[k];
    vmax = std::max(vmax,
                    dist3(s.ref.vx, s.ref.vy, s.ref.vz, std::vector<float>(s.ref.n, 0.f),
                          std::vector<float>(s.ref.n, 0.f), std::vector<float>(s.ref.n, 0.f), k));
    pmax = std::max({pmax, std::fabs(static_cast<double>(s.ref.ox[k])),
                     std::fabs(static_cast<double>(s.ref.oy[k])),
                     std::fabs(static_cast<double>(s.ref.oz[k]))});
  }
  EXPECT_EQ(ncand_diff, 0u) << what << ": candidate counts differ";
  // delta is a weighted mean of heights |v(q)| <= vmax with exp() weights (kExpRounding), then
  // rotated into the frame and added to p_S: 3 roundings at the coordinates' magnitude.
  const double tol = kExpRounding * vmax + 3.0 * ulp_of(pmax);
  Comparison c{what + " output |do|"}, w{what + " weight sum"};
  c.n = w.n = s.ref.n;
  for (std::size_t k = 0; k < s.ref.n; ++k) {
    c.add(k, dist3(s.ref.ox, s.ref.oy, s.ref.oz, s.ocl.ox, s.ocl.oy, s.ocl.oz, k), tol);
    // A sum of ncand weights in [0, 1], each within kExpRounding.
    w.add(k, std::fabs(static_cast<double>(s.ref.wsum[k]) - s.ocl.wsum[k]),
          kExpRounding * s.ref.wsum[k] + ulp_of(s.ref.wsum[k]) * s.ref.ncand[k]);
  }
  c.finish();
  w.finish();
}

void Stages::SimilarityMatchesReference() {
  compare_similarity(t_->similarity, data_.cloud.name + " similarity");
}

// DenoiseParams::self_weight: the point's own weight is the largest of its other candidates'
// (added after the walk), on the same inputs. The tolerances above hold unchanged: the own
// weight is one of the other weights, computed the same way.
void Stages::SelfWeightSimilarityMatchesReference() {
  StageParams sp = t_->sp;
  sp.self_weight = 1.f;
  auto ref = simfilter::pipeline::make_reference_backend();
  auto ocl = simfilter::pipeline::make_opencl_backend(shared_context());
  StageOutputs s{t_->similarity.ref, t_->similarity.ref};
  ref->similarity(t_->smooth_tree, sp, s.ref);
  ocl->similarity(t_->smooth_tree, sp, s.ocl);
  compare_similarity(s, data_.cloud.name + " similarity (self weight 1)");
  // The option is in effect: every non-isolated point's weight sum drops below the paper's
  // (its own weight 1 replaced by at most 1), and for most points strictly.
  std::size_t lower = 0, active = 0;
  for (std::size_t k = 0; k < s.ref.n; ++k) {
    if (s.ref.flags[k] & SF_FLAG_ISOLATED) continue;
    ++active;
    EXPECT_LE(s.ref.wsum[k], t_->similarity.ref.wsum[k] * (1.0f + 1e-6f)) << "point " << k;
    lower += s.ref.wsum[k] < t_->similarity.ref.wsum[k];
  }
  EXPECT_GT(lower, active / 2) << data_.cloud.name;
}

void Stages::BilateralStepMatchesReference() {
  const StageOutputs& s = t_->bilateral;
  Comparison c{data_.cloud.name + " bilateral |do|"};
  c.n = s.ref.n;
  expect_same_flags(s, c.what);
  const float r = t_->radius;
  for (std::size_t k = 0; k < s.ref.n; ++k) {
    const double e = dist3(s.ref.ox, s.ref.oy, s.ref.oz, s.ocl.ox, s.ocl.oy, s.ocl.oz, k);
    if (s.ref.flags[k] & SF_FLAG_BILATERAL) {
      c.add(k, e, 0.0);
      continue;
    }
    std::size_t cnt = 0;
    const Octree& tree = t_->noisy_tree;
    const sf_eig3 eg =
        ball_covariance(tree, tree.sorted_x()[k], tree.sorted_y()[k], tree.sorted_z()[k], r, &cnt);
    const double tn = eigvec_tolerance((eg.val[1] - eg.val[0]) / std::max(eg.val[2], FLT_MIN));
    if (tn < 0) {
      c.exclude();
      continue;
    }
    // o = p + (weighted mean of d_n, |d_n| <= r) n: exp() rounding and the normal's.
    const double mag =
        std::max({std::fabs(s.ref.ox[k]), std::fabs(s.ref.oy[k]), std::fabs(s.ref.oz[k])});
    c.add(k, e, kExpRounding * r + 2.0 * r * tn + 3.0 * ulp_of(mag));
  }
  c.finish();
}

TEST_P(Stages, GeometryStagesMatchReference) {
  McmStepsMatchReference();
  NormalsMatchReference();
  FramesMatchReference();
  BilateralStepMatchesReference();
}

TEST_P(Stages, DescriptorAndSimilarityStagesMatchReference) {
  ShepardDescriptorsMatchReference();
  RbfSolveDescriptorsMatchReference();
  SimilarityMatchesReference();
  SelfWeightSimilarityMatchesReference();
}

INSTANTIATE_TEST_SUITE_P(Clouds, Stages, ::testing::Values("cube", "cylinder", "fandisk", "bunny"));

}  // namespace
