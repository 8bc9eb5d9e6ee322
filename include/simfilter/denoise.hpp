// simfilter/denoise.hpp: the similarity-based filter (Digne 2012) and its baselines.
#pragma once
#include <array>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "simfilter/cloud.hpp"

namespace simfilter {

enum class Backend { Auto, OpenCL, Reference };

/// What each descriptor node samples (ALGORITHM.md section 4).
enum class DescriptorValue {
  HeightOfV,     ///< <V(q), n(p)>: the high-frequency field
  HeightOfGraph  ///< <q - p_S, n(p)>: the noisy point over the tangent plane
};

/// How scattered samples become grid-node values.
enum class Interpolation {
  NormalizedGaussian,  ///< Shepard / Nadaraya-Watson, width rbf_width grid spacings
  RbfSolve             ///< Gaussian RBF system with a small ridge, nearest samples only
};

/// What gives the smooth base p_S (ALGORITHM.md section 2).
enum class SmoothBase {
  Auto,      ///< Mcm; Bilateral in every pass when the input has thin walls (thin_walls), the
             ///< first pass's MCM stops early (mcm_stop) or collapses the shape (mcm_collapse),
             ///< its output does (output_collapse), or trusted input normals show thin parts
             ///< (separate_sides)
  Mcm,       ///< mean curvature motion: projection on the ball's regression plane
  Bilateral  ///< bilateral steps (section 7): edge-keeping, and a ball straddling two sheets of
             ///< a thin part does not pull its points together
};

/// How PCA normals are oriented.
enum class NormalOrientation {
  Auto,              ///< agree with input normals (nx, ny, nz) if present, else AwayFromCentroid
  AwayFromCentroid,  ///< <n, p - centroid of the cloud> >= 0
  TowardsViewpoint,  ///< <n, viewpoint - p> >= 0
  InputNormals       ///< agree with input normals; error if the file has none
};

/// An opened OpenCL device with its compiled kernels. Keep one and pass it in
/// DenoiseParams::context / BilateralParams::context to run many calls without opening the
/// device and compiling the kernels each time. Thread-safe; opaque.
class ComputeContext;

/// Opens the device `device` selects ("P:D" index or a name substring; "" = SIMFILTER_DEVICE,
/// else the first GPU, else the first device). Throws ComputeError when there is none or the
/// build has no OpenCL backend.
std::shared_ptr<ComputeContext> make_compute_context(const std::string& device = "");

/// Progress callback: stage name and fraction done in [0, 1]. Return false to cancel
/// (the call then throws simfilter::Cancelled and leaves the cloud unchanged).
using ProgressFn = std::function<bool(const std::string& stage, double fraction)>;

/// Every parameter of the filter, with its unit and default.
struct DenoiseParams {
  double radius = 0.0;         ///< ball radius, input length units; 0 = estimate from `neighbors`
  int neighbors = 30;          ///< mean ball count for the automatic radius (paper section 7.2)
  int neighbors_noisy = 0;     ///< automatic radius only: where the noise estimate at the
                               ///< `neighbors` radius exceeds `noisy_ball_pivot` x it, a ball of
                               ///< neighbors x (noise / radius / pivot)^2 points, at most this
                               ///< many, kept when its run stays on the MCM base with no check
                               ///< firing (else the `neighbors` run); 0 = off. bench/quality,
                               ///< "The noisy ball": at 45, 100k shapes 0.800 of the RMSE at 30,
                               ///< PCPNet 0.880, no cloud worse; off by default because a trial
                               ///< given up costs up to a pass (5e6 block 1.8 x the time)
  double noisy_ball_pivot = 0.25;  ///< see neighbors_noisy (0.3: 0.802 / 0.886 at 45)
  int mcm_iterations = 8;      ///< MCM projection steps for the smooth base
                               ///< (bench/quality: 4 and 12 within 0.05 of 8 on cube/cylinder)
  double mcm_stop = 0.8;       ///< end MCM early when step t >= 3 moves the points (median) more
                               ///< than mcm_stop x step t-1 (and more than 18 % of the first
                               ///< step): the motion has turned from removing noise to shrinking
                               ///< the shape; the positions after step t-2 are kept. Never when
                               ///< the input's noise estimate exceeds 0.55 x the radius (the
                               ///< noise fills the ball and the steps stay even while they remove
                               ///< it). 0 = always mcm_iterations steps. (bench/quality: PU-Net
                               ///< 5k cells won against bilateral from 1 to 56 of 60 with base
                               ///< Auto; the 100k synthetic shapes at 0.25-1 % noise never stop)
  double mcm_collapse = 1.25;  ///< Auto: when the first pass's MCM base (not stopped early)
                               ///< moved the median point more than this x the input's noise
                               ///< estimate, the bilateral base in every pass: MCM removed
                               ///< shape (noise alone moves a point by 0.674 of its deviation at
                               ///< the median). bench/quality, collapse: PU-Net chair 1 % reads
                               ///< 1.36 (1.702 -> 1.00 of the bilateral); every other cloud on
                               ///< the MCM base 0.63-0.92, the plate at 0.1 % noise 1.11.
                               ///< 0 = off
  double output_collapse = 0.72;  ///< Auto: when the first pass, on the MCM base, moved the
                                  ///< median point more than this x the input's noise estimate
                                  ///< from input to output, the pass is run again on the
                                  ///< bilateral base, and so is every later one: the filter
                                  ///< removed shape that the similarity step did not put back.
                                  ///< bench/quality, output collapse: PU-Net chair 2 % reads
                                  ///< 0.78 (1.224 -> 0.98 of the bilateral), every other cloud
                                  ///< on the MCM base 0.46-0.68. 0 = off
  double collapse_sigma_n_scale = 1.5;  ///< a bilateral base chosen by mcm_collapse or
                                        ///< output_collapse: the first pass's sigma_n is at
                                        ///< most this x the noise estimate (the thin parts
                                        ///< that MCM pulled together read as noise too: 1.10-
                                        ///< 1.56 x the true noise on the PU-Net chair, 1.00-
                                        ///< 1.22 on 54 other cells). bench/quality, output
                                        ///< collapse: chair 1 % 0.981 -> 0.890 of the bilateral
  SmoothBase base = SmoothBase::Auto;   ///< what the smooth base is (bench/quality: Auto wins
                                        ///< 59 of 60 PU-Net cells; the same on 100k)
  int base_iterations = 1;  ///< bilateral base: bilateral steps (bench/quality: 1 step and 2
                            ///< passes beat 2 steps)
  double base_sigma_n_scale = 2.25;  ///< bilateral base: the first pass's sigma_n = scale x
                                     ///< the noise estimate of local quadric fits (16 nearest,
                                     ///< read through a noisy plane's table); a later pass
                                     ///< scales it as one MCM step's displacement falls
                                     ///< (bench/quality, punet-bsn3: PU-Net 5k 58 of 60 cells,
                                     ///< geometric-mean ratio 0.806, against 57 and 0.807 at
                                     ///< 2.5 and 58 and 0.808 at 2; 1 % cells want narrower,
                                     ///< 3 % wider)
  double base_sigma_n = 0.0;  ///< bilateral base: the first pass's sigma_n, length units, when
                              ///< the noise is known (later passes scale it as above);
                              ///< 0 = base_sigma_n_scale x the estimate above
                              ///< (bench/quality, punet-known2: 2-2.5 x the noise's standard
                              ///< deviation on the bilateral base wins 59 of 60 PU-Net 5k cells,
                              ///< geometric-mean ratio 0.806-0.808; 1.5 x wins 60, at 0.849)
  int grid = 4;               ///< descriptor is grid x grid nodes over [-r, r]^2
  double sigma = 0.0;         ///< similarity width, length units; 0 = sigma_scale * noise estimate
  double sigma_scale = 0.35;  ///< automatic sigma = sigma_scale * 1.4826 median |<V, n>|
                              ///< (bench/quality, sigma-featureless: at the automatic cell
                              ///< scale and with sigma_scale_last 1, 0.35 is +0.8 / +1.2 /
                              ///< +3.4 % above the swept minimum on cube / cylinder / plate,
                              ///< cube edges 0.788 of CGAL's bilateral against 0.815 at 0.4;
                              ///< a cloud without features takes featureless_sigma_scale, a
                              ///< one-pass run sigma_scale_single)
  double sigma_scale_last = 1.0;    ///< sigma_scale of the last pass when passes > 1 (it sees
                                    ///< a cloud already denoised); 0 = sigma_scale (bench/quality,
                                    ///< edges-last: 100k cube 1.956 / 3.729 against 2.029 / 4.040
                                    ///< with 0.5 in both passes; PU-Net 56 of 60 as before)
  double sigma_scale_single = 0.5;  ///< sigma_scale of a run with passes = 1, which must keep
                                    ///< the edges and smooth the flats in one go; 0 = sigma_scale
                                    ///< (bench/quality, onepass: 100k cube 2.165 against 2.582 at
                                    ///< 0.325, cylinder 2.260 against 2.714)
  double sigma_scale_bilateral = 0.3;    ///< sigma_scale of a pass on the bilateral base, unless
                                         ///< it is the last of several; 0 = sigma_scale
                                         ///< (bench/quality, extra pass: PU-Net 5k, nearly all
                                         ///< on that base, with noisy_extra_pass: geometric-mean
                                         ///< ratio 0.769 at 0.3, 0.768 at 0.25, 0.775 at 0.35,
                                         ///< where 2 cells end worse than the noisy input)
  double sigma_scale_stopped = 0.2;      ///< sigma_scale of a pass whose MCM stopped early (V then
                                         ///< also holds shrinkage; bench/quality, MCM base: PU-Net
                                         ///< 48 of 60 cells, 44 at 0.3, 36 at 0.5)
  double featureless_sigma_scale = 2.5;  ///< automatic sigma only: every pass's factor is at
                                         ///< least this on a cloud without features (its input's
                                         ///< feature_share below featureless_share): with
                                         ///< nothing to keep, the widest weights average the
                                         ///< most (bench/quality, featureless: 100k sphere at
                                         ///< 0.5 % 0.853 -> 0.765, the swept floor 0.751).
                                         ///< 0 = off
  double featureless_share = 0.005;      ///< feature_share below which a cloud has no features
                                         ///< (the sphere reads under 0.001; every bench shape with
                                         ///< edges, grooves or thin parts 0.016 or more)
  double self_weight = 1.0;  ///< similarity weight of the point itself among its candidates:
                             ///< > 0 = self_weight x the largest weight of its other candidates
                             ///< (non-local means' usual choice; 1 when all those weights are
                             ///< 0); 0 = exp(0) = 1, as the paper, which outweighs every real
                             ///< match when the descriptors are noisy (bench/quality: with
                             ///< rbf_width 0.4, -1.8 % / -0.8 % RMSE on the 100k cube /
                             ///< cylinder; at rbf_width 0.5, 0.5 and 2 within 0.2 % of 1)
  int search = 2;            ///< candidate block half-width, in cells (1 = the 27-cell block;
                             ///< bench/quality: 2 lowers the cube's RMSE 4%, at little cost)
  double cell_scale = 0.0;   ///< octree cell edge, in radii (>= 1): with `search`, the size of
                             ///< the candidate block (bench/throughput: 1.0 is faster but 1.7%
                             ///< worse on the 100k cube and cylinder than 1.2). 0 = automatic:
                             ///< 1.6 on a cloud whose bounding-box diagonal spans 50 radii or
                             ///< more, else 1.2 (bench/quality, cell scale: 1.6 lowers the 100k
                             ///< shapes' RMSE by 0.5-5 % and PCPNet 100k's, for 4 % more time;
                             ///< on PU-Net 5k, 13-32 radii across, the wider block costs 1 %)
  DescriptorValue descriptor_value = DescriptorValue::HeightOfV;    ///< what the nodes sample
  Interpolation interpolation = Interpolation::NormalizedGaussian;  ///< samples -> nodes
  double rbf_width = 0.4;   ///< interpolation kernel width, in grid spacings (2r / grid)
                            ///< (bench/quality, with self_weight 1: 100k cube 2.029 against
                            ///< 2.107 at 1, edges 4.04 against 4.28; 0.5 and 0.3 within 0.6 %)
  int rbf_samples = 32;     ///< RbfSolve: nearest samples in the system (4..64)
  double rbf_ridge = 0.1;   ///< RbfSolve: ridge added to the unit kernel diagonal (unitless;
                            ///< 1e-3 interpolates the noise itself)
  double frame_gap = 1e-6;  ///< frame degenerate if the normal-covariance eigen-gap is below
                            ///< this (unitless: normals are unit vectors)
  bool mcm_inverse_density = false;  ///< MCM weights 1 / (neighbour's ball count), as CGAL
  double mcm_taper = 0.0;  ///< MCM weights fall linearly in d^2 from 1 at (1 - mcm_taper) r
                           ///< to 0 at r (fraction of r, 0..1; 0 = uniform ball, the paper):
                           ///< boundary points then enter the fit continuously, so rounding
                           ///< cannot flip a whole member (bench/RESULTS_opencl.md: 0.05
                           ///< costs the cube and cylinder 5-6% RMSE, hence off)
  NormalOrientation orientation = NormalOrientation::Auto;  ///< sign convention of normals
  std::array<double, 3> viewpoint{0.0, 0.0, 0.0};  ///< absolute coordinates, TowardsViewpoint
  int passes = 2;                  ///< whole-filter passes (>1: sigma re-estimated each pass;
                                   ///< bench/quality: the second pass lowers RMSE 4-7%, edges too)
  double noisy_extra_pass = 0.18;  ///< with passes >= 2 on the bilateral base: one pass more
                                   ///< when the input's noise estimate exceeds this x the radius
                                   ///< (sparse, noisy clouds, where two passes leave noise;
                                   ///< bench/quality, extra pass: with sigma_scale_bilateral
                                   ///< 0.3, PU-Net 5k geometric-mean ratio 0.798 -> 0.767, 59
                                   ///< of 60 cells as before, 3 % cells 0.835 -> 0.761; the
                                   ///< thresholds 0.12-0.22 give 0.769-0.771). Not where thin
                                   ///< walls or a collapse check chose that base: a third pass
                                   ///< pulls thin parts together. 0 = never
  bool reach_isolated = true;      ///< after the passes, move each isolated point (fewer than 4 in
                                   ///< its ball at some stage, so left where it was: a noise tail
                                   ///< more than about a radius off the surface) onto the plane of
                               ///< its 16 nearest filtered points, when that plane lies within 2
                               ///< radii and 8 x the input's noise estimate (further: a point of
                               ///< its own, a wire or a stray return, kept). bench/quality: 0.2-0.9
                               ///< % of the 100k shapes' points at 0.5 % noise held 40-60 % of the
                               ///< squared error (defaults-reach: cube 1.962 / 3.705 -> 1.463 /
                               ///< 2.985 surface / edge, sphere 2.501 -> 0.944)
  bool thin_walls = true;  ///< look for walls thinner than the ball (detect_thin_walls on the
                           ///< input: more than 10 % of the balls hold two separated sheets);
                           ///< where found, Auto takes the bilateral base (MCM pulls the two
                           ///< sheets together) and its automatic first-pass sigma_n is at most
                           ///< a third of the sheets' gap (the other sheet then weighs at most
                           ///< exp(-4.5) = 1 %). bench/quality, punet-walls: PU-Net casting
                           ///< 1 % 1.293 -> 0.683 of the bilateral, 57 of 60 cells; no other
                           ///< PU-Net cell, PCPNet cell or 100k shape reads as thin walls)
  bool separate_sides = true;  ///< when the normals are oriented by input normals (nx, ny, nz;
                               ///< orientation Auto or InputNormals): the bilateral base leaves
                               ///< out of a point's weighted mean every neighbour whose input
                               ///< normal points against the point's own (dot <= 0), so the
                               ///< two sides of a part thinner than the ball stay apart, as
                               ///< CGAL's bilateral does with its normal weight. A point whose
                               ///< normal agrees with under a quarter of its ball (a flipped
                               ///< sign) averages the whole ball; normals whose signs look
                               ///< random (report sides_agreement under 0.5) leave the sides
                               ///< off. With base Auto, a first pass that would keep the MCM
                               ///< base takes the bilateral one where the normals show the far
                               ///< side of thin parts behind in over 0.35 of the balls (report
                               ///< sides_opposite; reason "opposite normals"). Without input
                               ///< normals, see visibility_sides. bench/quality, input
                               ///< normals: PU-Net 5k with the true normals given, geometric-
                               ///< mean ratio to the bilateral 0.749 (orientation alone) ->
                               ///< 0.716, 60 of 60 cells
                               ///< (casting 2 % 1.185 -> 0.767, chair 2 % 1.076 -> 0.825); 5 %
                               ///< of the signs flipped 0.757 -> 0.734
  bool visibility_sides = true;  ///< with separate_sides, for points without input normals
                                 ///< orienting the normals: the first bilateral base reads each
                                 ///< point's side from outside (visibility_sides: its ball's
                                 ///< PCA normal signed towards the views that see it, 128
                                 ///< views) and keeps the sides apart as with input normals,
                                 ///< where the cloud reads as closed (report visibility, the
                                 ///< median decisiveness, at least 0.6: closed shapes 0.8-1.0,
                                 ///< open scans 0.07-0.32). Not on the MCM base, and the frames
                                 ///< stay oriented as without normals. bench/quality, sides
                                 ///< from visibility: PU-Net 5k 59 -> 60 of 60 cells won,
                                 ///< geometric-mean ratio to the bilateral 0.767 -> 0.738
                                 ///< (casting 2 % 1.185 -> 0.902); thinned PCPNet shapes and
                                 ///< the dragon 0.996 / 0.993 of their error without it.
                                 ///< Its cost: an open sheet beside a closed part (a ground
                                 ///< plane under a shape, on the bilateral base) takes sides
                                 ///< that follow its noise, +59-64 % on the plane there; turn
                                 ///< it off for such scenes
  Backend backend = Backend::Auto;  ///< Auto: OpenCL when a device is available, else reference
  std::string device;               ///< OpenCL device selector ("" = first GPU, else first device)
  std::shared_ptr<ComputeContext> context;  ///< OpenCL device to reuse (then `device` is
                                            ///< ignored); null = open one for this call
  bool opencl_tiles = true;  ///< OpenCL ball kernels (MCM, normals, frames, bilateral) on tiles
                             ///< of up to 16 points of a cell per work-item, their sums on
                             ///< vector lanes: on PoCL's CPU device those kernels 1.3-2.7x and
                             ///< 100k-point runs 1.2x faster (bench/RESULTS_opencl.md).
                             ///< false: one point per work-item, the same bits; measure both on
                             ///< a GPU, whose lanes are work-items
  int threads = 0;           ///< host threads, 0 = all
  ProgressFn progress;       ///< optional
};

/// Parameters of the bilateral baseline (ALGORITHM.md section 7).
struct BilateralParams {
  double radius = 0.0;         ///< ball radius, length units; 0 = estimate from neighbors
  int neighbors = 30;          ///< mean ball count for the automatic radius
  double sigma_d = 0.0;        ///< spatial width, length units; 0 = radius / 2
  double sigma_n = 0.0;        ///< normal-offset width, length units; 0 = sigma_n_scale * noise
  double sigma_n_scale = 1.0;  ///< automatic sigma_n = scale * 1.4826 median plane distance
  int iterations = 1;          ///< bilateral steps (octree rebuilt between steps)
  NormalOrientation orientation = NormalOrientation::Auto;  ///< unused: the step is sign-free
  Backend backend = Backend::Auto;                          ///< as DenoiseParams::backend
  std::string device;                                       ///< as DenoiseParams::device
  std::shared_ptr<ComputeContext> context;                  ///< as DenoiseParams::context
  bool opencl_tiles = true;                                 ///< as DenoiseParams::opencl_tiles
  int threads = 0;                                          ///< host threads, 0 = all
  ProgressFn progress;                                      ///< optional
};

struct StageTime {
  std::string name;
  double seconds = 0.0;         ///< wall time on the host
  double device_seconds = 0.0;  ///< OpenCL event-profiled kernel time, 0 for the reference
};

/// What a run did.
struct DenoiseReport {
  std::string backend;        ///< "reference" or "opencl"
  std::string device;         ///< OpenCL device name, empty for the reference
  std::string notice;         ///< one line on how the backend was chosen (Auto fell back), or empty
  double radius = 0.0;        ///< ball radius used, length units
  double cell_scale = 0.0;    ///< octree cell edge used, in radii (DenoiseParams::cell_scale)
  double sigma = 0.0;         ///< similarity width used (last pass), length units
  std::string base;           ///< the smooth base the passes used: "mcm" or "bilateral"
  std::string base_reason;    ///< why: "requested" (DenoiseParams::base), "thin walls", "MCM
                              ///< stopped early", "MCM collapse", "opposite normals", "output
                              ///< collapse" or "MCM kept" (SmoothBase::Auto)
  double base_sigma_n = 0.0;  ///< bilateral base: the first pass's normal-offset width, length
                              ///< units; 0 when the passes used MCM
  double noise = 0.0;         ///< the input's noise estimate (estimate_noise), length units, when
                              ///< the run needed it (bilateral base, collapse check, isolated
                              ///< points); 0 = not computed
  double mcm_collapse_reading = 0.0;     ///< SmoothBase::Auto: the first pass's MCM base moved the
                                         ///< median point this x `noise` (DenoiseParams::
                                         ///< mcm_collapse compares it); 0 = not read
  double output_collapse_reading = 0.0;  ///< SmoothBase::Auto: the first pass on the MCM base
                                         ///< moved the median point this x `noise` from input
                                         ///< to output (DenoiseParams::output_collapse
                                         ///< compares it); 0 = not read
  double feature_share = -1.0;  ///< the input's feature_share (DenoiseParams::featureless_share
                                ///< compares it); negative = not read (sigma given, or
                                ///< featureless_sigma_scale 0)
  int neighbors = 0;           ///< mean ball count the automatic radius was sized for (0: given)
  int neighbors_tried = 0;     ///< a larger ball tried by DenoiseParams::neighbors_noisy and
                               ///< given up (its run left the MCM base); 0 = none
  int octree_level = 0;
  int passes = 0;              ///< whole-filter passes run (DenoiseParams::passes, or one
                               ///< more: DenoiseParams::noisy_extra_pass)
  std::vector<int> mcm_steps;  ///< MCM steps kept in each pass run (mcm_stop may end MCM
                               ///< early; 0: the pass used the bilateral base)
  std::size_t points = 0;
  std::size_t invalid = 0;     ///< NaN / infinite coordinates, left untouched
  std::size_t isolated = 0;    ///< fewer than 4 points in the ball at some stage, not moved there
  std::size_t reached = 0;     ///< isolated points then moved onto their neighbours' plane
                               ///< (DenoiseParams::reach_isolated)
  std::size_t degenerate = 0;  ///< frames with a near-zero eigen-gap (deterministic tangent used)
  double thin_walls = 0.0;     ///< share of the input's balls holding two sheets (0 when not
                               ///< looked for: DenoiseParams::thin_walls off, or MCM base only)
  double wall_gap = 0.0;       ///< their median gap when over the 10 % that counts as thin
                               ///< walls, length units; 0 = no thin walls
  bool sides = false;          ///< the bilateral base kept the sides apart, by the input normals
                               ///< or by visibility (DenoiseParams::separate_sides,
                               ///< visibility_sides; sides_from says which)
  std::string sides_from;      ///< "input normals", "visibility" or "" (sides off)
  double visibility = -1.0;    ///< the median decisiveness visibility_sides read (sides from
                               ///< visibility at 0.6 and over); negative = not read
  double sides_agreement = -1.0;  ///< share of sampled points whose input normal agrees with
                                  ///< more than half of its 16 nearest: under 0.5 the signs are
                                  ///< taken as random and the sides stay off; negative = not read
  double sides_opposite = -1.0;  ///< share of sampled balls holding the far side of a thin part
                                 ///< behind their centre (input normals over 120 degrees apart),
                                 ///< less those holding it in front; negative = not read
  std::vector<StageTime> stages;
  double total_seconds = 0.0;
};

/// Per-point fields `denoise` can add to the cloud as extra attributes ("--dump").
struct DumpFields {
  bool smooth = false;      ///< smooth_x, smooth_y, smooth_z (p_S, absolute)
  bool height = false;      ///< v_x, v_y, v_z (V = p - p_S)
  bool normal = false;      ///< n_x, n_y, n_z
  bool tangent = false;     ///< t1_x, t1_y, t1_z
  bool descriptor = false;  ///< desc_0 .. desc_{G*G-1}
  bool weight_sum = false;  ///< weight_sum
  bool candidates = false;  ///< candidate_count
  /// Any field asked for (denoise then keeps the last pass's buffers to the end of the run).
  bool any() const {
    return smooth || height || normal || tangent || descriptor || weight_sum || candidates;
  }
};

/// Denoise the cloud in place: positions change, count, order and every attribute are kept.
DenoiseReport denoise(PointCloud& cloud, const DenoiseParams& params = {},
                      const DumpFields& dump = {});

/// MCM smoothing alone (the isotropic baseline): params.mcm_iterations projection steps.
DenoiseReport smooth(PointCloud& cloud, const DenoiseParams& params = {});

/// The bilateral baseline.
DenoiseReport bilateral(PointCloud& cloud, const BilateralParams& params = {});

/// Similarity of every point to point `index` (exp(-d2/sigma^2), in [0, 1]), as in Fig. 6: the
/// descriptors and sigma of denoise's first pass, on the base denoise takes (with base Auto and
/// output_collapse, that check runs one similarity stage to decide it).
std::vector<float> similarity_to(const PointCloud& cloud, std::size_t index,
                                 const DenoiseParams& params = {}, DenoiseReport* report = nullptr);

}  // namespace simfilter
