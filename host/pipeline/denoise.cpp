// denoise.cpp: orchestration of the filter and its baselines above the stage backend interface,
// shared by the reference and OpenCL backends so both run the identical flow.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <simfilter/denoise.hpp>
#include <simfilter/error.hpp>
#include <sstream>
#include <type_traits>
#include <utility>

#include "common/median.hpp"
#include "common/plane_fit.hpp"
#include "common/sf_morton.h"
#include "octree/sample_map.hpp"
#include "pipeline/stages.hpp"

#if defined(SIMFILTER_HAVE_OPENCL) && __has_include("opencl/opencl_backend.hpp")
#include "opencl/opencl_backend.hpp"
#define SIMFILTER_PIPELINE_OPENCL 1
#endif

namespace simfilter {
namespace pipeline {

namespace {

using Clock = std::chrono::steady_clock;

// Stage timings (summed over passes and iterations), progress and cancellation.
class Run {
 public:
  Run(const ProgressFn& progress, DenoiseReport& report) : progress_(progress), report_(report) {}

  // Report progress of the whole run; throws Cancelled when the callback says so. Never
  // backwards: a first pass run again (output_collapse) holds the fraction where it was.
  void tick(const std::string& stage, double fraction) {
    done_ = std::max(done_, std::clamp(fraction, 0.0, 1.0));
    if (progress_ && !progress_(stage, done_)) throw Cancelled();
  }

  template <class F>
  void timed(const std::string& stage, StageBackend* backend, F&& f) {
    const auto t0 = Clock::now();
    f();
    const double dev = backend ? backend->take_device_seconds() : 0.0;
    // A program build (seconds on a driver's first run, 0.1 s from its cache) is not the
    // stage's work: it is its own entry, so that the stages' times stay comparable.
    const double comp = backend ? backend->take_compile_seconds() : 0.0;
    const double sec = std::chrono::duration<double>(Clock::now() - t0).count();
    add(stage, std::max(0.0, sec - comp), dev);
    if (comp > 0.0) add("compile", comp, 0.0);
  }

 private:
  void add(const std::string& stage, double sec, double dev) {
    for (auto& s : report_.stages)
      if (s.name == stage) {
        s.seconds += sec;
        s.device_seconds += dev;
        return;
      }
    report_.stages.push_back({stage, sec, dev});
  }

  const ProgressFn& progress_;
  DenoiseReport& report_;
  double done_ = 0.0;
};

std::unique_ptr<StageBackend> choose_backend(Backend which, const std::string& device,
                                             const std::shared_ptr<ComputeContext>& context,
                                             bool tiles, DenoiseReport& report) {
#ifdef SIMFILTER_PIPELINE_OPENCL
  OpenCLTuning tuning;
  tuning.tiles = tiles;
  if (context && which != Backend::Reference) return make_opencl_backend(*context, tuning);
  if (which == Backend::OpenCL) return make_opencl_backend(device, tuning);
  if (which == Backend::Auto) {
    if (opencl_available()) return make_opencl_backend(device, tuning);
    report.notice = "no OpenCL device available: using the reference backend";
  }
#else
  (void)device;
  (void)context;
  (void)tiles;
  if (which == Backend::OpenCL)
    throw ComputeError("this build of simfilter has no OpenCL backend (use --backend reference)");
  if (which == Backend::Auto)
    report.notice = "OpenCL backend not built: using the reference backend";
#endif
  return make_reference_backend();
}

// The valid points of a cloud: positions (relative to the origin) and their cloud indices.
struct ValidPoints {
  std::vector<float> x, y, z;
  std::vector<std::uint32_t> index;
};

ValidPoints gather_valid(const PointCloud& cloud) {
  if (cloud.size() > std::numeric_limits<std::uint32_t>::max() - 1)
    throw UsageError("clouds of more than 2^32 - 2 points are not supported");
  ValidPoints v;
  for (auto* c : {&v.x, &v.y, &v.z}) c->reserve(cloud.size());  // no growth slack
  v.index.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud.valid(i)) continue;
    v.x.push_back(cloud.x[i]);
    v.y.push_back(cloud.y[i]);
    v.z.push_back(cloud.z[i]);
    v.index.push_back(static_cast<std::uint32_t>(i));
  }
  return v;
}

float choose_radius(const ValidPoints& v, double radius, int neighbors, int threads) {
  if (radius > 0.0) return static_cast<float>(radius);
  const float r = estimate_radius(v.x.data(), v.y.data(), v.z.data(), v.x.size(), neighbors,
                                  kRadiusSample, kRadiusSeed, threads);
  if (!(r > 0.f) || !std::isfinite(r))
    throw ComputeError("cannot estimate the radius: the balls of " + std::to_string(neighbors) +
                       " points have no size (the points are all or nearly all the same at "
                       "float32 precision); give the radius (--radius)");
  return r;
}

// Build the octree over (x, y, z) = the given buffers and permute every buffer into its sorted
// order, so that buffer index == sorted slot.
void build_sorted(Octree& tree, Buffers& b, std::vector<float>& x, std::vector<float>& y,
                  std::vector<float>& z, float cell_edge, int threads) {
  tree.build(x.data(), y.data(), z.data(), x.size(), cell_edge, threads);
  if (tree.num_points() != x.size()) throw ComputeError("non-finite position inside the filter");
  b.permute(tree.order());
}

void validate(const DenoiseParams& p) {
  auto bad = [](const std::string& what) { throw UsageError(what); };
  if (!(p.radius >= 0.0) || !std::isfinite(p.radius)) bad("radius must be >= 0 (0 = automatic)");
  if (p.radius == 0.0 && p.neighbors < 4) bad("neighbors must be >= 4");
  if (p.neighbors_noisy < 0) bad("neighbors-noisy must be >= 0 (0 = off)");
  if (!(p.noisy_ball_pivot > 0.0) || !std::isfinite(p.noisy_ball_pivot))
    bad("noisy-ball-pivot must be > 0");
  if (p.mcm_iterations < 0 || p.mcm_iterations > 1000) bad("mcm-iterations must be in [0, 1000]");
  if (!(p.mcm_taper >= 0.0 && p.mcm_taper <= 1.0)) bad("mcm-taper must be in [0, 1]");
  if (p.grid < 2 || p.grid > kMaxGrid) bad("grid must be in [2, " + std::to_string(kMaxGrid) + "]");
  if (!(p.sigma >= 0.0) || !std::isfinite(p.sigma)) bad("sigma must be >= 0 (0 = automatic)");
  if (!(p.sigma_scale > 0.0) || !std::isfinite(p.sigma_scale)) bad("sigma-scale must be > 0");
  // The factors that override sigma_scale for some passes: 0 falls back to it.
  for (auto [v, name] : {std::pair{p.sigma_scale_last, "sigma-scale-last"},
                         std::pair{p.sigma_scale_bilateral, "sigma-scale-bilateral"},
                         std::pair{p.sigma_scale_single, "sigma-scale-single"}})
    if (!(v >= 0.0) || !std::isfinite(v))
      bad(std::string(name) + " must be >= 0 (0 = sigma-scale)");
  if (!(p.self_weight >= 0.0) || !std::isfinite(p.self_weight))
    bad("self-weight must be >= 0 (0 = weight 1, as the paper)");
  if (p.search < 0 || p.search > 8) bad("search must be in [0, 8]");
  if (!(p.cell_scale == 0.0 || (p.cell_scale >= 1.0 && p.cell_scale <= 8.0)))
    bad("cell-scale must be 0 (automatic) or in [1, 8]");
  if (!(p.rbf_width > 0.0) || !std::isfinite(p.rbf_width)) bad("rbf-width must be > 0");
  if (p.rbf_samples < 4 || p.rbf_samples > kMaxRbfSamples)
    bad("rbf-samples must be in [4, " + std::to_string(kMaxRbfSamples) + "]");
  if (!(p.rbf_ridge > 0.0) || !std::isfinite(p.rbf_ridge)) bad("rbf-ridge must be > 0");
  if (!(p.frame_gap >= 0.0) || !std::isfinite(p.frame_gap)) bad("frame-gap must be >= 0");
  if (p.passes < 1 || p.passes > 100) bad("passes must be in [1, 100]");
  if (!(p.noisy_extra_pass >= 0.0) || !std::isfinite(p.noisy_extra_pass))
    bad("noisy-extra-pass must be >= 0 (0 = never)");
  if (!(p.mcm_stop >= 0.0) || !std::isfinite(p.mcm_stop)) bad("mcm-stop must be >= 0 (0 = off)");
  if (!(p.mcm_collapse >= 0.0) || !std::isfinite(p.mcm_collapse))
    bad("mcm-collapse must be >= 0 (0 = off)");
  if (!(p.output_collapse >= 0.0) || !std::isfinite(p.output_collapse))
    bad("output-collapse must be >= 0 (0 = off)");
  if (!(p.collapse_sigma_n_scale > 0.0) || !std::isfinite(p.collapse_sigma_n_scale))
    bad("collapse-sigma-n-scale must be > 0");
  if (!(p.sigma_scale_stopped > 0.0) || !std::isfinite(p.sigma_scale_stopped))
    bad("sigma-scale-stopped must be > 0");
  if (!(p.featureless_sigma_scale >= 0.0) || !std::isfinite(p.featureless_sigma_scale))
    bad("featureless-sigma-scale must be >= 0 (0 = off)");
  if (!(p.featureless_share >= 0.0 && p.featureless_share <= 1.0))
    bad("featureless-share must be in [0, 1]");
  if (p.base_iterations < 1 || p.base_iterations > 1000)
    bad("base-iterations must be in [1, 1000]");
  if (!(p.base_sigma_n_scale > 0.0) || !std::isfinite(p.base_sigma_n_scale))
    bad("base-sigma-n-scale must be > 0");
  if (!(p.base_sigma_n >= 0.0) || !std::isfinite(p.base_sigma_n))
    bad("base-sigma-n must be >= 0 (0 = automatic)");
  for (double c : p.viewpoint)
    if (!std::isfinite(c)) bad("viewpoint must be finite");
}

// Input normals (nx, ny, nz attributes) of the valid points, or empty.
bool input_normals(const PointCloud& cloud, const ValidPoints& v, std::vector<float>& nx,
                   std::vector<float>& ny, std::vector<float>& nz) {
  const Attribute* a[3] = {cloud.find("nx"), cloud.find("ny"), cloud.find("nz")};
  if (!a[0] || !a[1] || !a[2]) return false;
  nx.resize(v.index.size());
  ny.resize(v.index.size());
  nz.resize(v.index.size());
  for (std::size_t k = 0; k < v.index.size(); ++k) {
    nx[k] = static_cast<float>(a[0]->get(v.index[k]));
    ny[k] = static_cast<float>(a[1]->get(v.index[k]));
    nz[k] = static_cast<float>(a[2]->get(v.index[k]));
  }
  return true;
}

// Orientation convention of the normals: resolves Auto, fills orient_point.
void resolve_orientation(const PointCloud& cloud, const ValidPoints& v, NormalOrientation o,
                         const std::array<double, 3>& viewpoint, bool have_normals,
                         StageParams& sp) {
  if (o == NormalOrientation::Auto)
    o = have_normals ? NormalOrientation::InputNormals : NormalOrientation::AwayFromCentroid;
  if (o == NormalOrientation::InputNormals && !have_normals)
    throw UsageError("normal orientation 'input' needs nx, ny, nz properties in the input");
  sp.orientation = o;
  if (o == NormalOrientation::AwayFromCentroid) {
    double c[3] = {0.0, 0.0, 0.0};  // centroid in double, in input order: deterministic
    for (std::size_t k = 0; k < v.x.size(); ++k) {
      c[0] += v.x[k];
      c[1] += v.y[k];
      c[2] += v.z[k];
    }
    const double inv = v.x.empty() ? 0.0 : 1.0 / static_cast<double>(v.x.size());
    for (int a = 0; a < 3; ++a) sp.orient_point[a] = static_cast<float>(c[a] * inv);
  } else if (o == NormalOrientation::TowardsViewpoint) {
    for (int a = 0; a < 3; ++a)
      sp.orient_point[a] = static_cast<float>(viewpoint[a] - cloud.origin[a]);
  }
}

StageParams stage_params(const DenoiseParams& p, float radius, double diagonal) {
  StageParams sp;
  sp.radius = radius;
  sp.cell_edge = static_cast<float>(static_cast<double>(radius) *
                                    cell_scale_for(p, radius, diagonal));  // >= radius
  sp.grid = p.grid;
  sp.search = p.search;
  sp.descriptor_value = p.descriptor_value;
  sp.interpolation = p.interpolation;
  sp.rbf_width = static_cast<float>(p.rbf_width);
  sp.self_weight = static_cast<float>(p.self_weight);
  sp.rbf_samples = p.rbf_samples;
  sp.rbf_ridge = static_cast<float>(p.rbf_ridge);
  sp.frame_gap = static_cast<float>(p.frame_gap);
  sp.mcm_inverse_density = p.mcm_inverse_density;
  sp.mcm_taper = static_cast<float>(p.mcm_taper);
  return sp;
}

// Load one pass's input positions (valid points, in the order of `v`) into fresh buffers.
void load_positions(Buffers& b, const std::vector<float>& x, const std::vector<float>& y,
                    const std::vector<float>& z, const std::vector<float>& inx,
                    const std::vector<float>& iny, const std::vector<float>& inz) {
  b = Buffers();
  b.n = x.size();
  b.px = x;
  b.py = y;
  b.pz = z;
  b.sx = x;
  b.sy = y;
  b.sz = z;
  b.inx = inx;
  b.iny = iny;
  b.inz = inz;
  b.flags.assign(b.n, 0);
  b.input_index.resize(b.n);
  std::iota(b.input_index.begin(), b.input_index.end(), 0u);
}

// A step smaller than this fraction of the first pass's first step never ends MCM: on the 100k
// cylinder the curved side's steady shrinkage is 3.5 % of the first step, and those steps still
// lower the filter's error; the 100k sphere and plate at 1 % noise decay slowly to 0.11-0.13 by
// the eighth step (0.1 stopped them there, on the bilateral base at 1.7-1.9 x the error of full
// MCM), while every PU-Net 5k cell that stops does so at 0.24 or more (bench/quality,
// mcm-decay3).
constexpr double kMcmStopFloor = 0.18;

// When the noise fills the ball (the input's noise estimate above this x the radius; the
// estimate saturates near 0.66 r), MCM never stops early: the plane fits are then poor and the
// steps remove noise slowly, at a nearly even pace, which the stop read as shrinkage (a 30k
// sphere at 2 %, reading 0.66: steps 1, 0.83, 0.76, 0.67, 0.57 of the first, and 29.6 -> 16.9
// x 1e-3 without the stop; PCPNet cube 3 % and fandisk and armadillo 2-3 %, readings 0.66,
// 0.60-0.75 of their error with the stop; bench/quality, mcm-noisyball). Where the ball is large
// against the shape instead, an early flat run is shrinkage and MCM must stop: every PU-Net 5k cell
// reads 0.08-0.47, a sparse sphere 0.05.
constexpr double kNoisyBall = 0.55;

// Median displacement between the positions the tree was built over and b.s*, over the points
// that had a plane fit.
double median_step(const Octree& tree, const Buffers& b) {
  const auto& X = tree.sorted_x();
  const auto& Y = tree.sorted_y();
  const auto& Z = tree.sorted_z();
  std::vector<float> d;
  d.reserve(b.n);
  for (std::size_t k = 0; k < b.n; ++k)
    if (!(b.flags[k] & SF_FLAG_ISOLATED_MCM))
      d.push_back(std::sqrt(sf_dist2(b.sx[k], b.sy[k], b.sz[k], X[k], Y[k], Z[k])));
  return median(d);
}

// MCM: up to T projection steps, the octree rebuilt from the moved points before each; leaves
// the smooth positions in b.s* and every buffer in the sorted order of the last tree built.
// Returns the steps kept.
//
// Early stop (stop > 0): while MCM removes noise, each step moves the points (median) much
// less than the one before; once it only shrinks the shape (curvature, thin parts, features
// smaller than the ball), the steps stop shrinking. When step t >= 3 moves more than stop x
// step t-1 (and more than kMcmStopFloor x the first pass's first step, *first_step), step t-1
// was already mostly shrinkage: the positions after step t-2 are kept and MCM ends. Never with
// `noisy_ball` (kNoisyBall); the first step is still recorded.
int run_mcm(Run& run, StageBackend& be, Octree& tree, Buffers& b, const StageParams& sp,
            int iterations, int threads, double f0, double f1, double stop = 0.0,
            double* first_step = nullptr, bool built = false, bool noisy_ball = false) {
  double prev = 0.0;
  std::vector<float> kx, ky, kz;  // positions after step t-2, by input index
  for (int it = 0; it < iterations; ++it) {
    run.tick("mcm", f0 + (f1 - f0) * it / iterations);
    if (it > 0 || !built)  // built: the tree holds b.s* already
      run.timed("octree", nullptr,
                [&] { build_sorted(tree, b, b.sx, b.sy, b.sz, sp.cell_edge, threads); });
    run.timed("mcm", &be, [&] { be.mcm_step(tree, sp, b); });
    if (!(stop > 0.0) || !first_step) continue;
    const double step = median_step(tree, b);
    if (it == 0 && !(*first_step > 0.0)) *first_step = step;
    const auto& X = tree.sorted_x();
    const auto& Y = tree.sorted_y();
    const auto& Z = tree.sorted_z();
    // From the third step on: at high noise against the ball (1 % on the 100k cube) the second
    // step still moves as much as the first, and the decay starts later.
    if (!noisy_ball && it > 1 && step > stop * prev && step > kMcmStopFloor * *first_step) {
      for (std::size_t k = 0; k < b.n; ++k) {
        b.sx[k] = kx[b.input_index[k]];
        b.sy[k] = ky[b.input_index[k]];
        b.sz[k] = kz[b.input_index[k]];
      }
      return it - 1;
    }
    prev = step;
    kx.resize(b.n);
    ky.resize(b.n);
    kz.resize(b.n);
    for (std::size_t k = 0; k < b.n; ++k) {
      kx[b.input_index[k]] = X[k];
      ky[b.input_index[k]] = Y[k];
      kz[b.input_index[k]] = Z[k];
    }
  }
  return iterations;
}

// Noise estimate of the bilateral filter: 1.4826 x median displacement of one MCM step over
// the current positions (tree built over them); leaves b.s* unchanged and no flags set.
double mcm_displacement_scale(StageBackend& be, const Octree& tree, const StageParams& sp,
                              Buffers& b) {
  const std::vector<std::uint8_t> flags = b.flags;
  be.mcm_step(tree, sp, b);
  const double step = median_step(tree, b);
  b.sx = tree.sorted_x();
  b.sy = tree.sorted_y();
  b.sz = tree.sorted_z();
  b.flags = flags;
  return 1.4826 * step;
}

// Which base the passes use, decided in the first pass (SmoothBase::Auto).
struct BaseChoice {
  double first_step = 0.0;      // median displacement of the first pass's first MCM step
  double first_estimate = 0.0;  // the first bilateral-base pass's MCM noise estimate
  double first_width = 0.0;     // that pass's sigma_n
  double input_noise = -1.0;    // estimate_noise of the input, computed once (< 0: not yet)
  double feature_share = -1.0;  // feature_share of the input (< 0: not read)
  bool bilateral = false;       // Auto: thin walls, or the first pass's MCM stopped early
  bool decided = false;
  bool collapse = false;          // Auto took the bilateral base because MCM removed shape
  const char* reason = "";        // why the passes use the base they use (DenoiseReport)
  double collapse_reading = 0.0;  // first pass's MCM base: median displacement / input_noise
  double output_reading = 0.0;  // first pass on the MCM base: median input-to-output / input_noise
  // detect_thin_walls of the input (first pass; all 0: not read)
  ThinWalls walls;
  double sides_agreement = -1.0;  // read_sides of the input (< 0: not read)
  double sides_opposite = -1.0;
  bool trial = false;  // a grown ball's run (denoise): it stops once the base is bilateral
  // Bare points: the first bilateral base reads the sides from visibility (visibility_sides).
  bool visibility_pending = false;
  double visibility = -1.0;                   // its median decisiveness (< 0: not read)
  std::vector<float> side_x, side_y, side_z;  // the sides it kept, in valid order (else empty)
};

// The run's smooth base is the bilateral one: asked for, or chosen by SmoothBase::Auto.
bool runs_bilateral_base(const DenoiseParams& p, const BaseChoice& c) {
  return p.base == SmoothBase::Bilateral || (p.base == SmoothBase::Auto && c.bilateral);
}

// Input normals whose signs agree with their neighbours' at fewer sampled points than this are
// not oriented (random signs): separate_sides then stays off. bench/quality, input normals: the
// true normals of the 60 PU-Net cells read 0.64 (casting 3 %, its walls: half of a ball lies on
// the other side) to 1.0, the same with half of the signs flipped 0.34-0.43.
constexpr double kSidesAgreement = 0.5;
// The nearest points whose signs are counted: an even count, so that random signs agree with
// more than half of them at under half of the points (binomial: 0.40 for 16).
constexpr std::size_t kAgreementNeighbors = 16;

// A ball whose points include at least 1 / kOppositePart with a normal more than 120 degrees
// from its centre's (dot < -0.5) holds both sides of a part thinner than the ball when those
// points lie behind the centre (their mean height along its normal below the mean of the points
// facing its way, dot > 0.5): the far side of a thin solid. Flipped signs put such points in
// front as often as behind, so the reading counts the balls with them behind less those with
// them in front; over kOppositeShare, a cloud of thin parts (bench/quality, input normals:
// PU-Net casting and chair 0.49-0.69 with their true normals, every other PU-Net, PCPNet and
// 100k cloud 0.17 at most, 20 % of the signs flipped at most 0.17 off the casting and chair).
constexpr std::size_t kOppositePart = 5;
constexpr double kOppositeShare = 0.35;

struct SidesReading {
  double agreement = 1.0;  // share of samples agreeing with most of their nearest
  double opposite = 0.0;   // share of samples whose ball holds the far side, less in front
};

// Over the sampled points (at most 5,000, as detect_thin_walls; a ball of fewer than
// kAgreementNeighbors + 1 points is skipped): the share whose input normal (b.in*, in tree
// order) agrees, dot > 0, with more than half of its kAgreementNeighbors nearest, and the
// reading of both sides (kOppositePart).
SidesReading read_sides(const Octree& tree, const Buffers& b, float radius, int threads) {
  constexpr std::size_t kSample = 5000, kMinPerWorker = 256;
  const auto& X = tree.sorted_x();
  const auto& Y = tree.sorted_y();
  const auto& Z = tree.sorted_z();
  using Near = std::vector<std::pair<float, std::uint32_t>>;
  struct Read {
    bool agrees;
    int side;  // +1: the far side behind, -1: in front, 0: not both sides
  };
  const auto reads = octree_detail::map_balls<Read, Near>(
      tree, radius, kSample, kAgreementNeighbors + 1, threads, kMinPerWorker,
      [&](std::size_t k, const std::vector<std::uint32_t>& ball, Near& near) {
        auto dot = [&](std::uint32_t q) {
          return b.inx[k] * b.inx[q] + b.iny[k] * b.iny[q] + b.inz[k] * b.inz[q];
        };
        near.clear();
        std::size_t opposite = 0, facing = 0;
        double h_opposite = 0.0, h_facing = 0.0;  // summed heights along the centre's normal
        for (std::uint32_t q : ball) {
          if (q == k) continue;
          near.emplace_back(sf_dist2(X[k], Y[k], Z[k], X[q], Y[q], Z[q]), q);
          const float d = dot(q);
          if (!(d < -0.5f || d > 0.5f)) continue;
          const double h =
              b.inx[k] * (X[q] - X[k]) + b.iny[k] * (Y[q] - Y[k]) + b.inz[k] * (Z[q] - Z[k]);
          (d < 0.f ? h_opposite : h_facing) += h;
          ++(d < 0.f ? opposite : facing);
        }
        std::nth_element(near.begin(), near.begin() + (kAgreementNeighbors - 1), near.end());
        std::size_t same = 0;
        for (std::size_t j = 0; j < kAgreementNeighbors; ++j) same += dot(near[j].second) > 0.f;
        Read r{2 * same > kAgreementNeighbors, 0};
        if (kOppositePart * opposite >= near.size() && facing > 0)
          r.side = h_opposite / opposite < h_facing / facing ? 1 : -1;
        return r;
      });
  SidesReading r;
  if (reads.empty()) return r;
  const double n = static_cast<double>(reads.size());
  r.agreement = std::count_if(reads.begin(), reads.end(), [](Read v) { return v.agrees; }) / n;
  int side = 0;
  for (const Read& v : reads) side += v.side;
  r.opposite = side / n;
  return r;
}

// More than this share of balls holding two sheets is a cloud with walls thinner than the ball:
// 2-5 % on every bench cloud without such walls (sheets under 4 noise deviations apart, or none;
// 100k shapes, PU-Net), 19 % on the PU-Net casting at 1 % noise (bench/quality/walls.py).
constexpr double kThinWallShare = 0.1;
// The bilateral base's width on thin walls, in gaps: the other sheet, one gap away along the
// normal, weighs exp(-3^2 / 2) = 1 % of the point's own.
constexpr double kWallGapWidths = 3.0;

bool thin_walls_found(const BaseChoice& c) {
  return c.walls.fraction > kThinWallShare;
}

// Sides from visibility where the cloud reads as closed: points seen from one side only. The
// median decisiveness reads 0.73-1.0 on the PU-Net shapes, 1.0 on CGAL's anchor and fandisk,
// 0.10-0.33 on the data folder's open scans (bunny range scans, an RGB-D frame, airborne LiDAR,
// CGAL's b9), whose points the views see from both sides (bench/quality, sides from
// visibility).
constexpr double kVisibilityDecisive = 0.6;

// The first bilateral base of a run on bare points (choice.visibility_pending): the sides read
// from visibility over the tree, which must hold the pass's input (b.s* == b.p*), built here
// unless `built`. Kept, in b.in* and in valid order in the choice, where the cloud reads as
// closed; sp.sides then holds for every pass.
void read_visibility(Run& run, Octree& tree, Buffers& b, StageParams& sp, const DenoiseParams& p,
                     BaseChoice& choice, bool& built) {
  if (!choice.visibility_pending || choice.trial) return;
  choice.visibility_pending = false;
  if (!built)
    run.timed("octree", nullptr,
              [&] { build_sorted(tree, b, b.sx, b.sy, b.sz, sp.cell_edge, p.threads); });
  built = true;
  VisibilitySides v;
  run.timed("visibility", nullptr,
            [&] { v = visibility_sides(tree, sp.radius, kVisibilityDecisive, p.threads); });
  choice.visibility = v.decisive;
  if (v.x.size() != b.n) return;  // an open cloud
  for (auto* c : {&choice.side_x, &choice.side_y, &choice.side_z}) c->assign(b.n, 0.f);
  for (std::size_t k = 0; k < b.n; ++k) {
    const std::uint32_t i = b.input_index[k];
    choice.side_x[i] = v.x[k];
    choice.side_y[i] = v.y[k];
    choice.side_z[i] = v.z[k];
  }
  b.inx = std::move(v.x);
  b.iny = std::move(v.y);
  b.inz = std::move(v.z);
  sp.sides = true;
}

// The base choice's readings, as the report gives them.
void report_choice(DenoiseReport& r, const BaseChoice& c, const DenoiseParams& p,
                   const StageParams& sp) {
  r.base = runs_bilateral_base(p, c) ? "bilateral" : "mcm";
  r.base_reason = c.reason;
  r.base_sigma_n = c.first_width;
  r.noise = c.input_noise > 0.0 ? c.input_noise : 0.0;
  r.feature_share = c.feature_share;
  r.mcm_collapse_reading = c.collapse_reading;
  r.output_collapse_reading = c.output_reading;
  r.thin_walls = c.walls.fraction;
  r.wall_gap = thin_walls_found(c) ? c.walls.gap : 0.0;
  r.sides = sp.sides && r.base == "bilateral";
  r.sides_from = !r.sides ? "" : c.side_x.empty() ? "input normals" : "visibility";
  r.visibility = c.visibility;
  r.sides_agreement = c.sides_agreement;
  r.sides_opposite = c.sides_opposite;
}

// Median distance between the points of two position sets of the same size and order.
double median_distance(const std::vector<float>& ax, const std::vector<float>& ay,
                       const std::vector<float>& az, const std::vector<float>& bx,
                       const std::vector<float>& by, const std::vector<float>& bz) {
  std::vector<float> d(ax.size());
  for (std::size_t k = 0; k < d.size(); ++k)
    d[k] = std::sqrt(sf_dist2(ax[k], ay[k], az[k], bx[k], by[k], bz[k]));
  return median(d);
}

// Bilateral smooth base: `iterations` bilateral steps from b.s*, the octree rebuilt before each.
// The first pass's sigma_n: base_sigma_n when given, else base_sigma_n_scale x the quadric
// noise estimate of its input. A later pass scales it as the MCM noise estimate (one MCM step)
// fell from the first pass's. Leaves the result in b.s*.
void run_bilateral_base(Run& run, StageBackend& be, Octree& tree, Buffers& b, StageParams sp,
                        const DenoiseParams& p, double f0, double f1, BaseChoice& choice,
                        bool built = false) {
  sp.sigma_d = 0.5f * sp.radius;
  b.ox.assign(b.n, 0.f);
  b.oy.assign(b.n, 0.f);
  b.oz.assign(b.n, 0.f);
  for (int it = 0; it < p.base_iterations; ++it) {
    run.tick("mcm", f0 + (f1 - f0) * it / p.base_iterations);
    if (it > 0 || !built)  // built: the tree holds b.s* already
      run.timed("octree", nullptr,
                [&] { build_sorted(tree, b, b.sx, b.sy, b.sz, sp.cell_edge, p.threads); });
    if (it == 0)
      run.timed("mcm", &be, [&] {
        const double est = mcm_displacement_scale(be, tree, sp, b);
        if (!(choice.first_estimate > 0.0)) {
          choice.first_estimate = est;
          // The MCM estimate reads the shape's curvature and thin parts and the ball's
          // truncation of the noise besides the noise: 0.58-2.43 x the true noise over the
          // PU-Net cells, against 1.00-2.69 x for the quadric fits (bench/quality,
          // noise_estimators.py; punet-quad: geometric-mean ratio 0.833 against 0.859).
          if (p.base_sigma_n > 0.0) {
            choice.first_width = p.base_sigma_n;
          } else {  // the first pass's tree holds the input: reach_isolated reuses it
            if (choice.input_noise < 0.0)
              choice.input_noise = estimate_noise(tree, sp.radius, p.threads);
            // MCM pulled thin parts together: they read as noise in the estimate as well.
            choice.first_width =
                (choice.collapse ? std::min(p.base_sigma_n_scale, p.collapse_sigma_n_scale)
                                 : p.base_sigma_n_scale) *
                choice.input_noise;
            // Thin walls: a width that reaches the other sheet averages the two together
            // (bench/quality, punet-walls: on PU-Net casting 1 %, 2.5 x the estimate is 6.7 x
            // the noise).
            if (thin_walls_found(choice))
              choice.first_width = std::min(choice.first_width, choice.walls.gap / kWallGapWidths);
          }
        }
        const double w = choice.first_estimate > 0.0
                             ? choice.first_width * est / choice.first_estimate
                             : choice.first_width;  // noise-free input
        sp.sigma_n = static_cast<float>(std::max(w, 1e-6 * static_cast<double>(sp.radius)));
      });
    run.timed("mcm", &be, [&] {
      be.bilateral_step(tree, sp, b);
      b.sx.swap(b.ox);
      b.sy.swap(b.oy);
      b.sz.swap(b.oz);
    });
  }
  for (auto* v : {&b.ox, &b.oy, &b.oz}) std::vector<float>().swap(*v);  // free until similarity
  for (auto& f : b.flags)  // isolated in a base step: counted as isolated in MCM
    if (f & SF_FLAG_BILATERAL)
      f = static_cast<std::uint8_t>((f & ~SF_FLAG_BILATERAL) | SF_FLAG_ISOLATED_MCM);
}

// After the first pass, Auto on the MCM base: did the pass move the median point from input
// (b.p*) to output (b.o*) further than noise can? Noise alone: 0.57-0.68 x the estimate on
// every bench cloud on the MCM base; MCM's shrinkage that the similarity step did not put back
// reads more (bench/quality, output collapse: PU-Net chair 2 % 0.78). If so, switches the
// choice to the bilateral base.
bool output_collapsed(const Buffers& b, const DenoiseParams& p, BaseChoice& choice) {
  if (p.base != SmoothBase::Auto || choice.bilateral || !(p.output_collapse > 0.0) ||
      choice.input_noise < 0.0 || b.n == 0)
    return false;
  const double moved = median_distance(b.ox, b.oy, b.oz, b.px, b.py, b.pz);
  if (choice.input_noise > 0.0) choice.output_reading = moved / choice.input_noise;
  if (!(moved > p.output_collapse * choice.input_noise)) return false;
  choice.bilateral = true;
  choice.collapse = true;
  choice.reason = "output collapse";
  return true;
}

// The input's noise estimate, read once: the bilateral base reads it from the first pass's tree;
// else from a tree of its own over the cloud, which must still hold the input (non-finite
// points are not indexed).
double input_noise(BaseChoice& choice, const PointCloud& cloud, float radius, int threads) {
  if (choice.input_noise < 0.0) {
    Octree input;
    input.build(cloud.x.data(), cloud.y.data(), cloud.z.data(), cloud.size(), radius, threads);
    choice.input_noise = estimate_noise(input, radius, threads);
  }
  return choice.input_noise;
}

// After the first pass: one pass more on a sparse, noisy cloud (DenoiseParams::noisy_extra_pass)?
// The input's noise estimate against the radius tells how much noise a ball of the cloud still
// averages over; two passes on the bilateral base leave some where it is large (bench/quality,
// extra pass: on PU-Net 5k a third pass lowers the RMSE of nearly every cell above 0.18 x the
// radius and raises most below 0.15). Not where the base is bilateral for thin parts (walls,
// either collapse check): a third pass pulls them together (casting 1 %, chair 1 / 2 %: +7 /
// +5 / +1 %). Where the normals found them ("opposite normals") it may: the sides keep them
// apart (chair 2 / 3 % with their normals 0.825 / 0.883 of the bilateral, with the pass).
bool extra_pass(const DenoiseParams& p, BaseChoice& choice, const PointCloud& cloud, float radius) {
  if (p.passes < 2 || !(p.noisy_extra_pass > 0.0) || !runs_bilateral_base(p, choice) ||
      choice.collapse || thin_walls_found(choice))
    return false;
  return input_noise(choice, cloud, radius, p.threads) > p.noisy_extra_pass * radius;
}

// The filter up to the descriptors (and sigma) for one pass: smooth base, the smooth cloud's
// octree, V, normals, frames, descriptors. Buffers end in the smooth tree's sorted order.
// Returns the MCM steps kept (0 for a bilateral base; -1: a trial stopped, choice.trial).
// `last`: the last of several passes.
int run_analysis(Run& run, StageBackend& be, Octree& tree, Buffers& b, StageParams& sp,
                 const DenoiseParams& p, double f0, double f1, BaseChoice& choice, bool last) {
  const double span = f1 - f0;
  int steps = 0;
  bool mcm_stopped = false;
  auto on_bilateral_base = [&] { return runs_bilateral_base(p, choice); };
  bool built = false;  // the tree holds b.s* (the base's first step need not rebuild it)
  const bool first_auto = p.base == SmoothBase::Auto && !choice.decided;
  const bool walls = !choice.decided && p.thin_walls && p.base != SmoothBase::Mcm;
  // The collapse checks read the input's noise estimate.
  const bool checks = first_auto && (p.mcm_collapse > 0.0 || p.output_collapse > 0.0);
  // So does the early stop of an MCM base (kNoisyBall), Auto or requested.
  const bool gauge = !choice.decided && p.mcm_stop > 0.0 && p.base != SmoothBase::Bilateral;
  // A cloud without features takes a wider similarity width (featureless_sigma_scale).
  const bool shape = !choice.decided && p.sigma == 0.0 && p.featureless_sigma_scale > 0.0;
  // Input normals with random signs would split every ball at random: read them first.
  const bool sides = !choice.decided && sp.sides;
  if (walls || checks || gauge || shape || sides) {
    run.timed("octree", nullptr,
              [&] { build_sorted(tree, b, b.sx, b.sy, b.sz, sp.cell_edge, p.threads); });
    built = true;
  }
  if (sides) {
    SidesReading s;
    run.timed("base_choice", nullptr, [&] { s = read_sides(tree, b, sp.radius, p.threads); });
    choice.sides_agreement = s.agreement;
    choice.sides_opposite = s.opposite;
    sp.sides = s.agreement >= kSidesAgreement;  // for every pass
  }
  if (shape && choice.feature_share < 0.0)
    run.timed("base_choice", nullptr,
              [&] { choice.feature_share = feature_share(tree, sp.radius, p.threads); });
  if (walls) {
    // MCM pulls the two sheets of a wall thinner than the ball together; the bilateral base,
    // with its width under their gap, keeps them apart.
    run.timed("base_choice", nullptr,
              [&] { choice.walls = detect_thin_walls(tree, sp.radius, p.threads); });
    if (p.base == SmoothBase::Auto && thin_walls_found(choice)) {
      choice.bilateral = true;
      choice.reason = "thin walls";
    }
  }
  if (choice.trial && on_bilateral_base()) return -1;  // before the MCM it would not use
  // The noise estimate of the collapse checks and the early stop; reach_isolated and a bilateral
  // base reuse it.
  if ((checks || gauge) && !choice.bilateral && choice.input_noise < 0.0)
    run.timed("base_choice", nullptr,
              [&] { choice.input_noise = estimate_noise(tree, sp.radius, p.threads); });
  if (on_bilateral_base()) {
    read_visibility(run, tree, b, sp, p, choice, built);
    run_bilateral_base(run, be, tree, b, sp, p, f0, f0 + 0.4 * span, choice, built);
  } else {
    steps =
        run_mcm(run, be, tree, b, sp, p.mcm_iterations, p.threads, f0, f0 + 0.4 * span, p.mcm_stop,
                &choice.first_step, built, choice.input_noise > kNoisyBall * sp.radius);
    mcm_stopped = steps < p.mcm_iterations;
    // The MCM base moved the median point further than noise can: it removed shape (noise
    // alone moves a point by 0.674 of its deviation at the median; thin parts pulled
    // together read more). bench/quality, collapse: PU-Net chair 1 % 1.36 x the estimate.
    const bool check = first_auto && p.mcm_collapse > 0.0 && !mcm_stopped;
    const double moved = check ? median_distance(b.px, b.py, b.pz, b.sx, b.sy, b.sz) : 0.0;
    if (check && choice.input_noise > 0.0) choice.collapse_reading = moved / choice.input_noise;
    const bool collapsed = check && moved > p.mcm_collapse * choice.input_noise;
    // Trusted input normals show both sides of thin parts in many balls: MCM pulls the sides
    // together, the bilateral base keeps them apart (bench/quality, input normals: PU-Net chair
    // 2 % 1.076 -> 0.825 of the bilateral). After the two checks above, whose reasons set the
    // base's width and the extra pass.
    const bool opposite = first_auto && !mcm_stopped && !collapsed && sp.sides &&
                          choice.sides_opposite > kOppositeShare;
    if (first_auto && (mcm_stopped || collapsed || opposite)) {
      choice.reason = mcm_stopped ? "MCM stopped early"
                      : collapsed ? "MCM collapse"
                                  : "opposite normals";
      choice.collapse = collapsed;
      // The ball is large against the shape: MCM shrinks it from the second step on. The
      // bilateral base keeps it (bench/quality: PU-Net 5k 44 -> 56 of 60 cells won).
      choice.bilateral = true;
      b.sx = b.px;
      b.sy = b.py;
      b.sz = b.pz;
      bool input_tree = false;  // the tree holds MCM's last positions
      read_visibility(run, tree, b, sp, p, choice, input_tree);
      run_bilateral_base(run, be, tree, b, sp, p, f0, f0 + 0.4 * span, choice, input_tree);
      steps = 0;
      mcm_stopped = false;
    }
  }
  if (!choice.decided && !*choice.reason)
    choice.reason = p.base != SmoothBase::Auto ? "requested" : "MCM kept";
  choice.decided = true;
  if (choice.trial && on_bilateral_base()) return -1;  // before the passes it would not use
  const bool bilateral_base = on_bilateral_base();  // Auto may have switched above
  run.tick("octree", f0 + 0.4 * span);
  run.timed("octree", nullptr, [&] {
    build_sorted(tree, b, b.sx, b.sy, b.sz, sp.cell_edge, p.threads);
    tree.release_scratch();  // no rebuild until the next pass: 48 bytes per point less at the peak
    // The descriptors and the similarity outputs are sized by the stages that write them, not
    // here: alive through normals and frames they made those stages the peak (84 B/pt at G = 4).
    const std::size_t n = b.n;
    for (auto* v : {&b.vx, &b.vy, &b.vz, &b.nx, &b.ny, &b.nz, &b.t1x, &b.t1y, &b.t1z})
      v->assign(n, 0.f);
    b.grid = p.grid;
    for (std::size_t k = 0; k < n; ++k) {  // V = p - p_S
      b.vx[k] = b.px[k] - b.sx[k];
      b.vy[k] = b.py[k] - b.sy[k];
      b.vz[k] = b.pz[k] - b.sz[k];
    }
  });
  run.tick("normals", f0 + 0.5 * span);
  run.timed("normals", &be, [&] { be.normals(tree, sp, b); });
  run.tick("frames", f0 + 0.6 * span);
  run.timed("frames", &be, [&] { be.frames(tree, sp, b); });
  run.tick("descriptors", f0 + 0.7 * span);
  b.desc.assign(b.n * static_cast<std::size_t>(p.grid) * static_cast<std::size_t>(p.grid), 0.f);
  run.timed("descriptors", &be, [&] { be.descriptors(tree, sp, b); });
  run.timed("sigma", nullptr, [&] {
    if (p.sigma > 0.0) {
      sp.sigma = static_cast<float>(p.sigma);
      return;
    }
    // Robust noise estimate: 1.4826 x median |<V, n>| over points with a frame.
    std::vector<float> h;
    h.reserve(b.n);
    for (std::size_t k = 0; k < b.n; ++k)
      if (!(b.flags[k] & SF_FLAG_ISOLATED))
        h.push_back(std::fabs(b.vx[k] * b.nx[k] + b.vy[k] * b.ny[k] + b.vz[k] * b.nz[k]));
    // MCM stopped early: V holds the shape's shrinkage besides the noise (bench/quality).
    // A single pass must both keep the edges and smooth the flats, which two passes split
    // between a sharp first and a wide last factor. A pass on the bilateral base has its own
    // factor: the sharper first pass that keeps the MCM base's edges loses PU-Net cells on the
    // bilateral base (bench/quality, sigma-base).
    double scale = mcm_stopped                                       ? p.sigma_scale_stopped
                   : p.passes == 1 && p.sigma_scale_single > 0.0     ? p.sigma_scale_single
                   : last && p.sigma_scale_last > 0.0                ? p.sigma_scale_last
                   : bilateral_base && p.sigma_scale_bilateral > 0.0 ? p.sigma_scale_bilateral
                                                                     : p.sigma_scale;
    // Nothing to keep: the sharp factors that keep edges only hold back the averaging
    // (bench/quality, featureless).
    if (choice.feature_share >= 0.0 && choice.feature_share < p.featureless_share)
      scale = std::max(scale, p.featureless_sigma_scale);
    const double s = scale * 1.4826 * median(h);
    // A noise-free cloud gives 0: keep the weights defined (identical descriptors weigh 1).
    sp.sigma = static_cast<float>(std::max(s, 1e-6 * static_cast<double>(sp.radius)));
  });
  return steps;
}

// The similarity stage of a pass: its outputs (b.o*, b.wsum, b.ncand) sized here, not kept
// alive through the earlier stages.
void run_similarity(Run& run, StageBackend& be, const Octree& tree, const StageParams& sp,
                    Buffers& b) {
  for (auto* v : {&b.ox, &b.oy, &b.oz, &b.wsum}) v->assign(b.n, 0.f);
  b.ncand.assign(b.n, 0);
  run.timed("similarity", &be, [&] { be.similarity(tree, sp, b); });
}

// An attribute holding v as it is stored: float32 or uint32.
template <class T>
void add_attribute(PointCloud& cloud, const std::string& name, const std::vector<T>& v) {
  static_assert(std::is_same<T, float>::value || std::is_same<T, std::uint32_t>::value,
                "dump fields are float32 or uint32");
  Attribute a;
  a.name = name;
  a.type = std::is_same<T, float>::value ? ScalarType::Float32 : ScalarType::UInt32;
  a.bytes.resize(v.size() * sizeof(T));
  std::memcpy(a.bytes.data(), v.data(), a.bytes.size());
  cloud.put(std::move(a));
}

// Per-point fields of the last pass as extra attributes (0 for invalid points).
void write_dump(PointCloud& cloud, const Buffers& b, const ValidPoints& v, const DumpFields& dump) {
  const std::size_t n = cloud.size();
  auto field = [&](const std::vector<float>& src, double offset) {
    std::vector<float> out(n, 0.f);
    for (std::size_t k = 0; k < b.n; ++k)
      out[v.index[b.input_index[k]]] = static_cast<float>(offset + static_cast<double>(src[k]));
    return out;
  };
  if (dump.smooth) {
    add_attribute(cloud, "smooth_x", field(b.sx, cloud.origin[0]));
    add_attribute(cloud, "smooth_y", field(b.sy, cloud.origin[1]));
    add_attribute(cloud, "smooth_z", field(b.sz, cloud.origin[2]));
  }
  if (dump.height) {
    add_attribute(cloud, "v_x", field(b.vx, 0.0));
    add_attribute(cloud, "v_y", field(b.vy, 0.0));
    add_attribute(cloud, "v_z", field(b.vz, 0.0));
  }
  if (dump.normal) {
    add_attribute(cloud, "n_x", field(b.nx, 0.0));
    add_attribute(cloud, "n_y", field(b.ny, 0.0));
    add_attribute(cloud, "n_z", field(b.nz, 0.0));
  }
  if (dump.tangent) {
    add_attribute(cloud, "t1_x", field(b.t1x, 0.0));
    add_attribute(cloud, "t1_y", field(b.t1y, 0.0));
    add_attribute(cloud, "t1_z", field(b.t1z, 0.0));
  }
  if (dump.descriptor) {
    const std::size_t gg = static_cast<std::size_t>(b.grid) * static_cast<std::size_t>(b.grid);
    for (std::size_t c = 0; c < gg; ++c) {
      std::vector<float> out(n, 0.f);
      for (std::size_t k = 0; k < b.n; ++k) out[v.index[b.input_index[k]]] = b.desc[k * gg + c];
      add_attribute(cloud, "desc_" + std::to_string(c), out);
    }
  }
  if (dump.weight_sum) add_attribute(cloud, "weight_sum", field(b.wsum, 0.0));
  if (dump.candidates) {
    std::vector<std::uint32_t> out(n, 0);
    for (std::size_t k = 0; k < b.n; ++k) out[v.index[b.input_index[k]]] = b.ncand[k];
    add_attribute(cloud, "candidate_count", out);
  }
}

// DenoiseParams::reach_isolated. The stages leave a point whose ball holds fewer than
// SF_MIN_BALL points where it is: with noise near a third of the radius (the 100k shapes at
// 0.5 %), the Gaussian tail beyond about 3.5 deviations, 0.2-0.9 % of the points, keeps its
// full offset. Each such point moves onto the plane of its 16 nearest filtered points (their
// own outputs are final, so the order of the points does not matter), unless that plane lies
// further than 2 radii or kTailNoise x the input's noise estimate (`noise`), or they do not
// lie within 4 radii: then it is a point of its own (a wire or a pole in a sparse scan, a
// stray return), not noise. Returns the number moved. x, y, z: the valid points' outputs;
// ever: their flags over all passes.
std::size_t reach_isolated(std::vector<float>& x, std::vector<float>& y, std::vector<float>& z,
                           const std::vector<std::uint8_t>& ever, float radius, double noise,
                           int threads) {
  constexpr unsigned kMask = SF_FLAG_ISOLATED | SF_FLAG_ISOLATED_MCM;
  constexpr std::size_t kNear = 16;
  constexpr double kTailNoise = 8.0;  // a Gaussian tail beyond 8 deviations: 1e-15 of the points
  const double reach = std::min(2.0 * radius, kTailNoise * noise);
  std::vector<std::uint32_t> lost, kept;
  for (std::uint32_t i = 0; i < ever.size(); ++i) (ever[i] & kMask ? lost : kept).push_back(i);
  if (lost.empty() || kept.size() < kNear || !(radius > 0.f)) return 0;
  std::vector<float> kx(kept.size()), ky(kept.size()), kz(kept.size());
  for (std::size_t j = 0; j < kept.size(); ++j) {
    kx[j] = x[kept[j]];
    ky[j] = y[kept[j]];
    kz[j] = z[kept[j]];
  }
  Octree tree;
  tree.build(kx.data(), ky.data(), kz.data(), kept.size(), radius, threads);
  const auto& X = tree.sorted_x();
  const auto& Y = tree.sorted_y();
  const auto& Z = tree.sorted_z();
  std::vector<std::uint32_t> ball;
  std::vector<std::pair<float, std::uint32_t>> near;
  std::size_t count = 0;
  for (const std::uint32_t i : lost) {
    const float px = x[i], py = y[i], pz = z[i];
    float r = radius;
    for (int grow = 0; grow <= 2; ++grow, r *= 2.f) {  // r, 2r, 4r
      ball.clear();
      tree.ball(px, py, pz, r, ball);
      if (ball.size() >= kNear) break;
    }
    if (ball.size() < kNear) continue;
    near.clear();
    for (const std::uint32_t q : ball) near.emplace_back(sf_dist2(px, py, pz, X[q], Y[q], Z[q]), q);
    std::partial_sort(near.begin(), near.begin() + kNear, near.end());  // ties: slot order
    const PlaneFit f = fit_plane(
        X, Y, Z, kNear, [&](std::size_t j) { return near[j].second; }, Eigen::Vector3d(px, py, pz));
    const Eigen::Vector3d& n = f.normal;
    const double h = n.dot(f.centroid);  // the plane's offset from the point along its normal
    if (!(std::fabs(h) <= reach)) continue;
    x[i] = static_cast<float>(px + h * n.x());  // the tree holds copies of the kept points
    y[i] = static_cast<float>(py + h * n.y());
    z[i] = static_cast<float>(pz + h * n.z());
    ++count;
  }
  return count;
}

std::size_t count_flags(const std::vector<std::uint8_t>& flags, unsigned mask) {
  std::size_t c = 0;
  for (std::uint8_t f : flags) c += (f & mask) ? 1 : 0;
  return c;
}

// Common start of every entry point: report header, backend, valid points, radius.
struct Setup {
  DenoiseReport report;
  std::unique_ptr<StageBackend> backend;
  ValidPoints valid;
  float radius = 0.f;
  double diagonal = 0.0;  // of the valid points' bounding box
  Clock::time_point start = Clock::now();
};

void setup(Setup& s, const PointCloud& cloud, Backend which, const std::string& device,
           const std::shared_ptr<ComputeContext>& context, bool tiles, double radius, int neighbors,
           int threads, const ProgressFn& progress) {
  if (threads < 0) throw UsageError("threads must be >= 0 (0 = all)");
  s.backend = choose_backend(which, device, context, tiles, s.report);
  s.report.backend = s.backend->name();
  s.report.device = s.backend->device();
  s.report.points = cloud.size();
  Run run(progress, s.report);
  run.tick("radius", 0.0);
  run.timed("radius", nullptr, [&] {
    s.valid = gather_valid(cloud);
    s.report.invalid = cloud.size() - s.valid.index.size();
    if (s.valid.index.size() >= SF_MIN_BALL)
      s.radius = choose_radius(s.valid, radius, neighbors, threads);
    if (!s.valid.x.empty()) {
      double d2 = 0.0;
      for (const auto* c : {&s.valid.x, &s.valid.y, &s.valid.z}) {
        const auto mm = std::minmax_element(c->begin(), c->end());
        d2 += (double(*mm.second) - *mm.first) * (double(*mm.second) - *mm.first);
      }
      s.diagonal = std::sqrt(d2);
    }
  });
  s.report.radius = s.radius;
  if (radius <= 0.0) s.report.neighbors = neighbors;
}

// The stage parameters of a run, its cell scale reported.
StageParams run_stage_params(const DenoiseParams& p, Setup& s) {
  s.report.cell_scale = cell_scale_for(p, s.radius, s.diagonal);
  return stage_params(p, s.radius, s.diagonal);
}

// The stage parameters of a run whose normals are oriented (denoise, similarity_to): the input
// normals read into inx, iny, inz (kept only where they orient the normals), the orientation
// resolved, and the sides kept apart where the input normals orient them.
StageParams oriented_stage_params(const PointCloud& cloud, const DenoiseParams& p, Setup& s,
                                  std::vector<float>& inx, std::vector<float>& iny,
                                  std::vector<float>& inz) {
  const bool have_normals = input_normals(cloud, s.valid, inx, iny, inz);
  StageParams sp = run_stage_params(p, s);
  resolve_orientation(cloud, s.valid, p.orientation, p.viewpoint, have_normals, sp);
  const bool input = sp.orientation == NormalOrientation::InputNormals;
  if (!input) inx.clear(), iny.clear(), inz.clear();
  sp.sides = p.separate_sides && input;
  return sp;
}

// End of a run: the last stage at 100% (a last chance to cancel), total time.
void finish(Setup& s, const ProgressFn& progress, const char* last_stage) {
  if (progress && !progress(last_stage, 1.0)) throw Cancelled();
  s.report.total_seconds = std::chrono::duration<double>(Clock::now() - s.start).count();
}

// Fewer valid points than a plane fit needs: every valid point stays, the run ends here.
bool too_few_to_fit(Setup& s, const ProgressFn& progress) {
  if (s.valid.index.size() >= SF_MIN_BALL) return false;
  s.report.isolated = s.valid.index.size();
  finish(s, progress, "radius");
  return true;
}

// Write positions held in working order (buffer index k) back to the cloud's points.
void store_positions(PointCloud& cloud, const Setup& s, const Buffers& b,
                     const std::vector<float>& x, const std::vector<float>& y,
                     const std::vector<float>& z) {
  for (std::size_t k = 0; k < b.n; ++k) {
    const std::uint32_t i = s.valid.index[b.input_index[k]];
    cloud.x[i] = x[k];
    cloud.y[i] = y[k];
    cloud.z[i] = z[k];
  }
}

}  // namespace

// DenoiseParams::cell_scale = 0: the candidate block (2 search + 1 cells a side) is wider on a
// cloud that spans many balls, and stays narrow where it would reach round much of the shape
// (bench/quality, cell scale: 1.6 lowers the 100k shapes' RMSE 0.5-5 % and PCPNet 100k's; on
// PU-Net 5k, 13-32 radii across, it costs 1 %).
constexpr double kNarrowCellScale = 1.2;
constexpr double kWideCellScale = 1.6;
constexpr double kWideBlockSpan = 50.0;  // bounding-box diagonal, in radii

double cell_scale_for(const DenoiseParams& p, double radius, double diagonal) {
  if (p.cell_scale > 0.0) return p.cell_scale;
  return diagonal >= kWideBlockSpan * radius ? kWideCellScale : kNarrowCellScale;
}

}  // namespace pipeline

using namespace pipeline;

#ifndef SIMFILTER_PIPELINE_OPENCL
std::shared_ptr<ComputeContext> make_compute_context(const std::string&) {
  throw ComputeError("this build of simfilter has no OpenCL backend");
}
#endif

namespace {

// The automatic radius with DenoiseParams::neighbors_noisy on: the noise is read at the
// `neighbors` radius first.
bool reads_noisy_ball(const DenoiseParams& p) {
  return p.radius <= 0.0 && p.neighbors_noisy > p.neighbors;
}

// The ball for the automatic radius (DenoiseParams::neighbors_noisy): `neighbors`, or more
// where the noise fills much of that ball. bench/quality, "The ball size": the best ball grows
// with the noise estimate over the k = 30 radius (45-60 points from about 0.35, 10-50 % lower
// RMSE on the dense shapes); the checks that choose the base were fitted at k = 30, so the
// larger ball is only kept where its run stays on the MCM base (denoise below). `radius`: the
// `neighbors` radius it read, for the run at `neighbors` to reuse (0: not read).
int grown_neighbors(const PointCloud& cloud, const DenoiseParams& p, float* radius) {
  *radius = 0.f;
  if (!reads_noisy_ball(p)) return p.neighbors;
  ValidPoints v = gather_valid(cloud);
  if (v.index.size() <= static_cast<std::size_t>(p.neighbors_noisy)) return p.neighbors;
  const float r = choose_radius(v, 0.0, p.neighbors, p.threads);
  *radius = r;
  Octree tree;
  tree.build(v.x.data(), v.y.data(), v.z.data(), v.x.size(), r, p.threads);
  const double g = estimate_noise(tree, r, p.threads) / r / p.noisy_ball_pivot;
  const double k = p.neighbors * g * g;
  if (!(k > p.neighbors)) return p.neighbors;
  return static_cast<int>(std::lround(std::min<double>(k, p.neighbors_noisy)));
}

// One denoise run at the given parameters. With `rejected` set (a trial of a grown ball), the
// run stops as soon as it leaves the MCM base (a check chose the bilateral base, or the first
// pass's output collapsed) and leaves the cloud as it was.
DenoiseReport denoise_run(PointCloud& cloud, const DenoiseParams& params, const DumpFields& dump,
                          bool* rejected) {
  Setup s;
  setup(s, cloud, params.backend, params.device, params.context, params.opencl_tiles, params.radius,
        params.neighbors, params.threads, params.progress);
  if (too_few_to_fit(s, params.progress)) return s.report;
  Run run(params.progress, s.report);
  std::vector<float> inx, iny, inz;
  StageParams sp = oriented_stage_params(cloud, params, s, inx, iny, inz);

  // The positions of each pass in valid order; the valid points' own copy is not needed past
  // the orientation, and x, y, z are freed while a pass runs (its buffers hold them).
  std::vector<float> x = std::move(s.valid.x), y = std::move(s.valid.y), z = std::move(s.valid.z);
  std::vector<std::uint8_t> ever(s.valid.index.size(), 0);  // flags over all passes, valid order
  BaseChoice choice;
  choice.trial = rejected != nullptr;
  choice.visibility_pending = params.separate_sides && params.visibility_sides && inx.empty();
  Octree tree;
  Buffers b;
  int passes = params.passes;  // noisy_extra_pass may add one, decided after the first
  for (int pass = 0; pass < passes; ++pass) {
    const double f0 = 0.05 + 0.95 * pass / passes;
    const double f1 = 0.05 + 0.95 * (pass + 1) / passes;
    const bool seen = !choice.side_x.empty();  // sides from visibility, read in the first pass
    load_positions(b, x, y, z, seen ? choice.side_x : inx, seen ? choice.side_y : iny,
                   seen ? choice.side_z : inz);
    for (auto* v : {&x, &y, &z}) std::vector<float>().swap(*v);
    const int steps = run_analysis(run, *s.backend, tree, b, sp, params, f0, f0 + 0.85 * (f1 - f0),
                                   choice, pass > 0 && pass + 1 == passes);
    if (steps < 0) {  // a trial left the MCM base (choice.trial)
      *rejected = true;
      return s.report;
    }
    s.report.passes = pass + 1;
    s.report.mcm_steps.push_back(steps);
    run.tick("similarity", f0 + 0.85 * (f1 - f0));
    run_similarity(run, *s.backend, tree, sp, b);
    for (auto* v : {&x, &y, &z}) v->resize(b.n);
    for (std::size_t k = 0; k < b.n; ++k) {
      const std::uint32_t i = b.input_index[k];
      x[i] = b.ox[k];
      y[i] = b.oy[k];
      z[i] = b.oz[k];
      ever[i] |= b.flags[k];
    }
    if (pass == 0 && output_collapsed(b, params, choice)) {
      if (rejected) {
        *rejected = true;
        return s.report;
      }
      // Again from the input, on the bilateral base (b.p* still hold the input).
      for (std::size_t k = 0; k < b.n; ++k) {
        const std::uint32_t i = b.input_index[k];
        x[i] = b.px[k];
        y[i] = b.py[k];
        z[i] = b.pz[k];
      }
      std::fill(ever.begin(), ever.end(), std::uint8_t{0});
      s.report.mcm_steps.clear();
      pass = -1;
    } else if (pass == 0 && extra_pass(params, choice, cloud, sp.radius)) {
      ++passes;  // the first pass is never the last of several: it ran as it would have
    }
  }
  s.report.octree_level = tree.grid().level;
  s.report.degenerate = count_flags(b.flags, SF_FLAG_DEGENERATE);
  // The passes' buffers (about 150 B/pt) and tree are done with unless a dump reads them:
  // freed, reach_isolated's own tree over the outputs no longer adds to the run's peak
  // (bench/throughput: 1e6 block 420 -> 332 MB, as without reach_isolated).
  if (!dump.any()) {
    b = Buffers();
    tree = Octree();
  }
  if (params.reach_isolated)
    run.timed("isolated", nullptr, [&] {
      if (count_flags(ever, SF_FLAG_ISOLATED | SF_FLAG_ISOLATED_MCM) == 0) return;
      // The input's noise bounds how far a noise tail can lie (the cloud is still the input).
      s.report.reached =
          reach_isolated(x, y, z, ever, s.radius,
                         input_noise(choice, cloud, s.radius, params.threads), params.threads);
    });
  s.report.sigma = sp.sigma;
  report_choice(s.report, choice, params, sp);
  s.report.isolated = count_flags(ever, SF_FLAG_ISOLATED | SF_FLAG_ISOLATED_MCM);
  finish(s, params.progress, "similarity");  // the cloud is still unchanged here
  for (std::size_t k = 0; k < s.valid.index.size(); ++k) {
    const std::uint32_t i = s.valid.index[k];
    cloud.x[i] = x[k];
    cloud.y[i] = y[k];
    cloud.z[i] = z[k];
  }
  if (dump.any()) write_dump(cloud, b, s.valid, dump);
  return s.report;
}

// A run's report with the noisy-ball reading (and a trial given up) counted in its time.
DenoiseReport with_time(DenoiseReport r, const char* stage, double seconds) {
  r.stages.insert(r.stages.begin(), StageTime{stage, seconds, 0.0});
  r.total_seconds += seconds;
  return r;
}

}  // namespace

DenoiseReport denoise(PointCloud& cloud, const DenoiseParams& params, const DumpFields& dump) {
  validate(params);
  Clock::time_point start = Clock::now();
  float r0 = 0.f;
  const int k = grown_neighbors(cloud, params, &r0);
  const double reading = std::chrono::duration<double>(Clock::now() - start).count();
  // The run at `neighbors` takes the radius just read rather than estimating it again (the
  // same float, so the same run), and reports the ball it was sized for.
  DenoiseParams at_neighbors = params;
  if (r0 > 0.f) at_neighbors.radius = r0;
  auto run_at_neighbors = [&](const DenoiseParams& q) {
    DenoiseReport r = denoise_run(cloud, q, dump, nullptr);
    if (r0 > 0.f) r.neighbors = params.neighbors;
    return r;
  };
  if (k > params.neighbors) {
    DenoiseParams grown = params;
    grown.neighbors = k;
    double reached = 0.0;  // the trial's progress, where a run given up leaves the bar
    if (params.progress)
      grown.progress = [&](const std::string& stage, double f) {
        reached = std::max(reached, f);
        return params.progress(stage, f);
      };
    bool rejected = false;
    start = Clock::now();
    DenoiseReport r = denoise_run(cloud, grown, dump, &rejected);
    if (!rejected) return with_time(r, "noisy ball", reading);
    const double trial = std::chrono::duration<double>(Clock::now() - start).count();
    DenoiseParams rest = at_neighbors;  // the run at `neighbors` fills the rest of the bar
    if (params.progress)
      rest.progress = [&](const std::string& stage, double f) {
        return params.progress(stage, f >= 1.0 ? 1.0 : reached + (1.0 - reached) * f);
      };
    DenoiseReport again = run_at_neighbors(rest);
    again.neighbors_tried = k;
    return with_time(with_time(again, "grown ball trial", trial), "noisy ball", reading);
  }
  DenoiseReport r = run_at_neighbors(at_neighbors);
  return reads_noisy_ball(params) ? with_time(r, "noisy ball", reading) : r;
}

DenoiseReport smooth(PointCloud& cloud, const DenoiseParams& params) {
  validate(params);
  Setup s;
  setup(s, cloud, params.backend, params.device, params.context, params.opencl_tiles, params.radius,
        params.neighbors, params.threads, params.progress);
  if (too_few_to_fit(s, params.progress)) return s.report;
  Run run(params.progress, s.report);
  const StageParams sp = run_stage_params(params, s);
  Octree tree;
  Buffers b;
  load_positions(b, s.valid.x, s.valid.y, s.valid.z, {}, {}, {});
  run_mcm(run, *s.backend, tree, b, sp, params.mcm_iterations, params.threads, 0.05, 1.0);
  s.report.octree_level = tree.grid().level;
  s.report.isolated = count_flags(b.flags, SF_FLAG_ISOLATED_MCM);
  finish(s, params.progress, "mcm");
  store_positions(cloud, s, b, b.sx, b.sy, b.sz);
  return s.report;
}

DenoiseReport bilateral(PointCloud& cloud, const BilateralParams& params) {
  if (!(params.radius >= 0.0) || !std::isfinite(params.radius))
    throw UsageError("radius must be >= 0 (0 = automatic)");
  if (params.radius == 0.0 && params.neighbors < 4) throw UsageError("neighbors must be >= 4");
  if (!(params.sigma_d >= 0.0) || !(params.sigma_n >= 0.0) || !std::isfinite(params.sigma_d) ||
      !std::isfinite(params.sigma_n))
    throw UsageError("sigma-d and sigma-n must be >= 0 (0 = automatic)");
  if (!(params.sigma_n_scale > 0.0) || !std::isfinite(params.sigma_n_scale))
    throw UsageError("sigma-n-scale must be > 0");
  if (params.iterations < 1 || params.iterations > 1000)
    throw UsageError("iterations must be in [1, 1000]");
  Setup s;
  setup(s, cloud, params.backend, params.device, params.context, params.opencl_tiles, params.radius,
        params.neighbors, params.threads, params.progress);
  if (too_few_to_fit(s, params.progress)) return s.report;
  Run run(params.progress, s.report);
  StageParams sp;
  sp.radius = s.radius;
  sp.sigma_d = params.sigma_d > 0.0 ? static_cast<float>(params.sigma_d) : 0.5f * s.radius;
  Octree tree;
  Buffers b;
  load_positions(b, s.valid.x, s.valid.y, s.valid.z, {}, {}, {});
  std::vector<std::uint8_t> ever(b.n, 0);
  for (int it = 0; it < params.iterations; ++it) {
    run.tick("bilateral", 0.05 + 0.95 * it / params.iterations);
    run.timed("octree", nullptr,
              [&] { build_sorted(tree, b, b.px, b.py, b.pz, sp.radius, params.threads); });
    if (it == 0) {
      if (params.sigma_n > 0.0) {
        sp.sigma_n = static_cast<float>(params.sigma_n);
      } else {
        // Noise estimate: 1.4826 x median distance of a point to its ball's regression plane
        // (the displacement of one MCM step).
        run.timed("sigma", &*s.backend, [&] {
          s.backend->mcm_step(tree, sp, b);
          std::vector<float> d;
          d.reserve(b.n);
          for (std::size_t k = 0; k < b.n; ++k)
            if (!(b.flags[k] & SF_FLAG_ISOLATED_MCM))
              d.push_back(
                  std::sqrt(sf_dist2(b.sx[k], b.sy[k], b.sz[k], b.px[k], b.py[k], b.pz[k])));
          const double est = params.sigma_n_scale * 1.4826 * median(d);
          sp.sigma_n = static_cast<float>(std::max(est, 1e-6 * static_cast<double>(sp.radius)));
          b.flags.assign(b.n, 0);
        });
      }
      s.report.sigma = sp.sigma_n;
      b.ox.assign(b.n, 0.f);
      b.oy.assign(b.n, 0.f);
      b.oz.assign(b.n, 0.f);
    }
    run.timed("bilateral", s.backend.get(), [&] { s.backend->bilateral_step(tree, sp, b); });
    b.px.swap(b.ox);
    b.py.swap(b.oy);
    b.pz.swap(b.oz);
  }
  for (std::size_t k = 0; k < b.n; ++k) ever[b.input_index[k]] |= b.flags[k];
  s.report.octree_level = tree.grid().level;
  s.report.isolated = count_flags(ever, SF_FLAG_BILATERAL);
  finish(s, params.progress, "bilateral");
  store_positions(cloud, s, b, b.px, b.py, b.pz);
  return s.report;
}

std::vector<float> similarity_to(const PointCloud& cloud, std::size_t index,
                                 const DenoiseParams& params, DenoiseReport* report) {
  validate(params);
  if (index >= cloud.size())
    throw UsageError("point " + std::to_string(index) + " is out of range (the cloud has " +
                     std::to_string(cloud.size()) + " points)");
  if (!cloud.valid(index))
    throw UsageError("point " + std::to_string(index) + " has a non-finite coordinate");
  Setup s;
  setup(s, cloud, params.backend, params.device, params.context, params.opencl_tiles, params.radius,
        params.neighbors, params.threads, params.progress);
  std::vector<float> out(cloud.size(), 0.f);
  if (s.valid.index.size() < SF_MIN_BALL)
    throw UsageError("the cloud has fewer than 4 valid points: no descriptors");
  Run run(params.progress, s.report);
  std::vector<float> inx, iny, inz;
  StageParams sp = oriented_stage_params(cloud, params, s, inx, iny, inz);
  Octree tree;
  Buffers b;
  load_positions(b, s.valid.x, s.valid.y, s.valid.z, inx, iny, inz);
  BaseChoice choice;
  run_analysis(run, *s.backend, tree, b, sp, params, 0.05, 0.5, choice, false);  // first pass
  // As denoise: the first pass again on the bilateral base when its output moved further from
  // the input than noise can (output_collapse), so that the descriptors are those it filters.
  if (params.base == SmoothBase::Auto && !choice.bilateral && params.output_collapse > 0.0) {
    run_similarity(run, *s.backend, tree, sp, b);
    if (output_collapsed(b, params, choice)) {
      load_positions(b, s.valid.x, s.valid.y, s.valid.z, inx, iny, inz);
      run_analysis(run, *s.backend, tree, b, sp, params, 0.5, 0.95, choice, false);
    }
  }
  // Same distance and weight as the similarity stage: d2 = |P(p) - P(q)|^2 / G^2.
  const std::size_t gg = static_cast<std::size_t>(b.grid) * static_cast<std::size_t>(b.grid);
  std::size_t kp = b.n;
  for (std::size_t k = 0; k < b.n; ++k)
    if (s.valid.index[b.input_index[k]] == index) kp = k;
  if (b.flags[kp] & SF_FLAG_ISOLATED)
    throw UsageError("point " + std::to_string(index) +
                     " has fewer than 4 points in its ball: no descriptor");
  const float inv_gg = 1.0f / static_cast<float>(gg);
  const float inv_s2 = 1.0f / (sp.sigma * sp.sigma);
  for (std::size_t q = 0; q < b.n; ++q) {
    if (b.flags[q] & SF_FLAG_ISOLATED) continue;
    float d2 = 0.f;
    for (std::size_t i = 0; i < gg; ++i) {
      const float t = b.desc[kp * gg + i] - b.desc[q * gg + i];
      d2 = d2 + t * t;
    }
    out[s.valid.index[b.input_index[q]]] = SF_EXP(-((d2 * inv_gg) * inv_s2));
  }
  s.report.sigma = sp.sigma;
  report_choice(s.report, choice, params, sp);
  s.report.octree_level = tree.grid().level;
  s.report.isolated = count_flags(b.flags, SF_FLAG_ISOLATED | SF_FLAG_ISOLATED_MCM);
  s.report.degenerate = count_flags(b.flags, SF_FLAG_DEGENERATE);
  finish(s, params.progress, "descriptors");
  if (report) *report = s.report;
  return out;
}

}  // namespace simfilter
