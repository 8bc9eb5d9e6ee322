// stages.hpp: the pipeline's structure-of-arrays buffers and the stage backend interface that the
// scalar reference and the OpenCL backend both implement, stage by stage, to float rounding.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/sf_geom.h"
#include "simfilter/denoise.hpp"
#include "simfilter/octree.hpp"

namespace simfilter::pipeline {

// ---------------------------------------------------------------------------------------------
// Conventions every backend follows (the OpenCL kernels must reproduce them to float rounding):
//
// * Only valid (finite) points enter the buffers. All buffers are in *working order*: the sorted
//   order of the octree the stage is given, so that buffer index == octree sorted slot. The
//   orchestration permutes every buffer after each octree build; `input_index` maps back.
// * Positions are float32, relative to the cloud's origin (bounding-box centre, in double).
// * Neighbourhoods: Octree::ball(p, r) (inclusive, self included), candidates:
//   Octree::candidates(p, search). Every sum over a neighbourhood is accumulated in float32 in
//   that canonical order (block cells dz, dy, dx from -h to +h; sorted slot order inside a cell),
//   one term at a time, as `acc = acc + term`.
// * Covariances (MCM, normals, bilateral): offsets d = q - p (p the query point), inv = 1.0f / k
//   (k = ball count as float), first pass m = sf_scale(sum d, inv), second pass
//   M = sf_sym3_scale(sum sf_sym3_add_outer((d - m)), inv) with (d - m) = sf_sub(sf_sub(q, p), m);
//   weighted (inverse density): sums of w d and w, sf_sym3_add_outer_w, inv = 1 / sum w.
//   Eigen-problems with sf_eig_sym3 (kernels/common/sf_geom.h). Gaussians are
//   SF_EXP(-(x * inv)) with inv = 1.0f / (2 s^2) or 1.0f / sigma^2 precomputed, as written below.
// * Reference implementation of each formula: host/reference/reference_backend.cpp.
// * Flags: SF_FLAG_* bits of sf_geom.h, OR-ed over stages.
// ---------------------------------------------------------------------------------------------

/// Parameters of the stages in the form the backends use them (float32, lengths in the cloud's
/// units). Filled by the orchestration from DenoiseParams / BilateralParams.
// The octree cell edge in radii for a run: DenoiseParams::cell_scale, or when that is 0 the
// automatic choice by the cloud's bounding-box diagonal (denoise.cpp).
double cell_scale_for(const DenoiseParams& p, double radius, double diagonal);

struct StageParams {
  float radius = 0.f;     ///< ball radius r
  float cell_edge = 0.f;  ///< octree cell edge the pipeline builds with (>= radius)
  int grid = 4;           ///< G
  int search = 1;         ///< candidate block half-width in cells
  DescriptorValue descriptor_value = DescriptorValue::HeightOfV;
  Interpolation interpolation = Interpolation::NormalizedGaussian;
  float rbf_width = 1.f;    ///< kernel width s = rbf_width * 2r/G
  int rbf_samples = 32;     ///< RbfSolve: nearest samples kept (<= kMaxRbfSamples)
  float rbf_ridge = 0.1f;   ///< RbfSolve: ridge added to the kernel matrix diagonal (unitless)
  float frame_gap = 1e-6f;  ///< degenerate frame if lambda1 - lambda2 < frame_gap (unitless)
  bool mcm_inverse_density = false;  ///< MCM: weight neighbours by 1 / their own ball count
  float mcm_taper = 0.f;  ///< MCM: ball-boundary taper width, fraction of r (0 = uniform ball)
  /// Resolved orientation: AwayFromCentroid, TowardsViewpoint or InputNormals (never Auto).
  NormalOrientation orientation = NormalOrientation::AwayFromCentroid;
  float orient_point[3] = {0.f, 0.f, 0.f};  ///< centroid or viewpoint, relative to the origin
  float sigma = 0.f;                        ///< similarity width (length)
  float self_weight = 0.f;  ///< similarity: 0 = own weight 1; > 0 = that x max of the others
  float sigma_d = 0.f;      ///< bilateral spatial width (length)
  float sigma_n = 0.f;      ///< bilateral normal-offset width (length)
  bool sides = false;  ///< bilateral: leave out the neighbours whose input normal (b.in*) points
                       ///< against the point's own (DenoiseParams::separate_sides)
};

/// Largest nearest-sample count of the ridge RBF solve (bounds private arrays in kernels).
constexpr int kMaxRbfSamples = 64;
/// Largest descriptor grid G (bounds private arrays in kernels).
constexpr int kMaxGrid = 8;

/// The pipeline's per-point buffers, structure of arrays, all of length n (desc: n * G * G),
/// in working order. Which stage writes what is listed in StageBackend.
struct Buffers {
  std::size_t n = 0;
  int grid = 4;
  std::vector<float> px, py, pz;     ///< noisy positions of this pass (the input p)
  std::vector<float> sx, sy, sz;     ///< smooth positions p_S (MCM output)
  std::vector<float> vx, vy, vz;     ///< V = p - p_S
  std::vector<float> nx, ny, nz;     ///< unit normals of the smooth cloud, oriented
  std::vector<float> t1x, t1y, t1z;  ///< first principal direction, unit, tangent; t2 = n x t1
  std::vector<float> inx, iny, inz;  ///< input normals (only for NormalOrientation::InputNormals)
  std::vector<std::uint8_t> flags;   ///< SF_FLAG_* bits
  std::vector<float> desc;           ///< descriptors: point k's node (i, j) at k*G*G + j*G + i
  std::vector<float> wsum;           ///< similarity: sum of weights (self included)
  std::vector<std::uint32_t> ncand;  ///< similarity: candidates visited (self included)
  std::vector<float> ox, oy, oz;     ///< output positions
  std::vector<std::uint32_t> input_index;  ///< working index -> index in the caller's cloud

  /// Size every buffer for n points and grid g (contents unspecified, flags zero).
  void resize(std::size_t count, int g);
  /// Reorder every non-empty buffer: new[k] = old[perm[k]].
  void permute(const std::vector<std::uint32_t>& perm);
};

/// One virtual function per stage. Inputs must be as described; a stage writes only the
/// buffers it lists. `tree` is always built over the positions the stage queries, and those
/// positions are tree.sorted_{x,y,z}() == the corresponding buffer (working order = sorted order).
class StageBackend {
 public:
  virtual ~StageBackend() = default;
  virtual std::string name() const = 0;  ///< "reference" or "opencl"
  virtual std::string device() const { return {}; }
  /// Kernel time of the last stage call (event profiling), 0 for the reference.
  virtual double take_device_seconds() { return 0.0; }
  /// Wall time the stage calls since the last take spent building (or waiting for) device
  /// programs, 0 for the reference; reported as a stage of its own, "compile".
  virtual double take_compile_seconds() { return 0.0; }

  /// One MCM step. Reads the current positions (tree.sorted_*), writes b.s{x,y,z}: each point
  /// projected on the regression plane of its ball, p - <p - c, n> n computed as
  /// p + <m, n> n with m the mean offset (see conventions). Fewer than SF_MIN_BALL in the ball:
  /// copied unchanged and SF_FLAG_ISOLATED_MCM set. With p.mcm_inverse_density the centroid and
  /// covariance weight each neighbour q by 1 / |B(q)| (weights normalised by their sum). With
  /// p.mcm_taper > 0 every member's weight is multiplied by sf_taper_weight(|q - p|^2, r^2,
  /// sf_taper_inv_shell(r, mcm_taper)) (1 inside (1 - taper) r, 0 at r): weighted sums as above.
  virtual void mcm_step(const Octree& tree, const StageParams& p, Buffers& b) = 0;

  /// Normals: reads b.s* (== tree sorted positions), b.in* for InputNormals; writes b.n*.
  /// PCA of the ball, smallest eigenvector, sign so that <n, ref> >= 0 with ref = p_S - point
  /// (AwayFromCentroid), point - p_S (TowardsViewpoint) or the input normal (InputNormals); if
  /// <n, ref> < 0 then n = -n. Fewer than SF_MIN_BALL: n = (0, 0, 1), SF_FLAG_ISOLATED set.
  virtual void normals(const Octree& tree, const StageParams& p, Buffers& b) = 0;

  /// Frames: reads b.s*, b.n*, flags; writes b.t1*. For each non-isolated point: neighbour
  /// normals (non-isolated ball members, self included) flipped to <n_q, n_p> >= 0, centred
  /// covariance C (two passes, as the conventions, offsets being the normals themselves);
  /// e1 = eigenvector of the largest eigenvalue; t1 = normalise(e1 - <e1, n> n). Degenerate if
  /// val[2] - val[1] < frame_gap or |e1 - <e1, n> n| < 1e-3: t1 = sf_fallback_tangent(n) and
  /// SF_FLAG_DEGENERATE set. Isolated points get sf_fallback_tangent(n).
  virtual void frames(const Octree& tree, const StageParams& p, Buffers& b) = 0;

  /// Descriptors: reads b.s*, b.v*, b.p* (HeightOfGraph), b.n*, b.t1*, flags; writes b.desc and
  /// may negate b.t1* (orientation rule, sf_orientation_flip / sf_rotate180). Samples: the
  /// members q of B(p_S) (all of them), (a, b) = (<q_S - p_S, t1>, <q_S - p_S, t2>), value
  /// h = <V(q), n(p)> or <q - p_S, n(p)>. Nodes x_i = -r + (i + 0.5) * (2r / G).
  /// NormalizedGaussian: s = rbf_width * 2r/G, w = exp(-((a - x_i)^2 + (b - y_j)^2) / (2 s^2)),
  /// node = sum(w h) / sum(w) (0 if sum(w) == 0). RbfSolve: the rbf_samples samples nearest to
  /// p_S (3D distance, ties by canonical order), K_ij = exp(-|u_i - u_j|^2 / (2 s^2)) +
  /// ridge * [i == j], K c = h (sf_cholesky_solve), node = sum_j c_j exp(-|node - u_j|^2/(2s^2));
  /// falls back to NormalizedGaussian if the solve fails. Isolated points: all nodes 0.
  virtual void descriptors(const Octree& tree, const StageParams& p, Buffers& b) = 0;

  /// Similarity weighting and update: reads b.s*, b.v*, b.n*, b.t1*, b.desc, flags; writes
  /// b.o*, b.wsum, b.ncand. For each non-isolated p, candidates q = non-isolated points of
  /// tree.candidates(p_S, search) (p included), d2 = (sum_k (P_k(p) - P_k(q))^2) * (1/G^2) (nodes
  /// in index order), w = SF_EXP(-(d2 * (1 / sigma^2))), v(q) = (<V,t1>, <V,t2>, <V,n>)(q) in q's
  /// frame, delta = sum(w v) / sum(w), o = p_S + ((delta_x t1 + delta_y t2) + delta_z n), t2 = n x
  /// t1. Isolated points: o = p (not moved), wsum = 0, ncand = 0. With p.self_weight > 0 the
  /// point itself is skipped in the walk (wmax = the largest other w, taken as
  /// `wmax = w > wmax ? w : wmax` from 0) and added after it, last, with w = p.self_weight *
  /// wmax (1 if wmax == 0).
  virtual void similarity(const Octree& tree, const StageParams& p, Buffers& b) = 0;

  /// One bilateral step (ALGORITHM.md section 7). Reads tree.sorted_* (== b.p*), writes b.o*:
  /// PCA normal n_p of the ball (as normals(), unoriented); over the ball d_d^2 = |q - p|^2,
  /// d_n = <n_p, q - p>, w = exp(-d_d^2 / (2 sigma_d^2)) * exp(-d_n^2 / (2 sigma_n^2)),
  /// o = p + (sum(w d_n) / sum(w)) n_p. Fewer than SF_MIN_BALL: o = p, SF_FLAG_BILATERAL set.
  /// p.sides: the sums leave out the q whose input normal has <in_p, in_q> <= 0 (sf_dot; the
  /// PCA normal still fits the whole ball, and p itself always counts), unless fewer than
  /// 1 / SF_SIDE_TRUST of the other q agree with p's: then the whole ball's sums.
  virtual void bilateral_step(const Octree& tree, const StageParams& p, Buffers& b) = 0;
};

/// The scalar single-threaded reference backend (host/reference/).
std::unique_ptr<StageBackend> make_reference_backend();

// The OpenCL backend plugs in by providing host/opencl/opencl_backend.hpp, declaring in this
// namespace:
//   bool opencl_available();  // a usable device exists (never throws)
//   std::unique_ptr<StageBackend> make_opencl_backend(const std::string& device,
//                                                     const OpenCLTuning& tuning);  // ComputeError
// host/pipeline/denoise.cpp includes it when it exists (__has_include) and SIMFILTER_HAVE_OPENCL.

}  // namespace simfilter::pipeline
