// simfilter/octree.hpp: a single-level linear octree (Morton-sorted cells) for ball and
// similarity-candidate queries, shared by the CPU reference and, as plain arrays, by the kernels.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace simfilter {

/// One finite point while the octree build sorts it (internal to the build).
struct OctreeSortRecord {
  std::uint64_t key;
  std::uint32_t index;
  float x, y, z;
};

/// The cubic grid of one octree level: cell (i, j, k) spans min + [i, i+1) * cell along x, etc.
/// Cell coordinates are computed by sf_cell_coord() in kernels/common/sf_morton.h, the same
/// code on host and device, so both agree bit for bit.
struct OctreeGrid {
  float min[3] = {0.f, 0.f, 0.f};  ///< lower corner of the enclosing cube
  float cell = 1.f;                ///< cell edge h: the requested edge plus a rounding margin
  float inv_cell = 1.f;            ///< 1 / cell, as used in the cell-coordinate computation
  int level = 0;                   ///< 0..21
  std::uint32_t dim = 1;           ///< cells per axis, 2^level
};

/// Linear octree over the finite points of a cloud. Points with a NaN or infinite coordinate
/// are not indexed (never anyone's neighbour). Not thread-safe to build; const queries are.
class Octree {
 public:
  static constexpr std::uint32_t kNone = 0xffffffffu;

  /// Build over n points with a cell edge of min_cell_edge (the ball radius) plus a margin, at
  /// the shallowest level whose 2^level cells cover the finite points' bounding box, so the
  /// edge / radius ratio does not depend on the box (where 2^21 cells of that edge cannot cover
  /// the box: level 21 and the edge that covers it). Degenerate boxes (flat, a line, one point)
  /// are handled. threads = 0: use all hardware threads.
  /// The edge must exceed min_cell_edge by a relative margin of 2^(level-20) + 2^-16, so that
  /// float rounding of cell coordinates never puts two points closer than the edge more than
  /// one cell apart. Rebuilding the same object reuses its buffers (MCM rebuilds every step).
  void build(const float* x, const float* y, const float* z, std::size_t n, float min_cell_edge,
             int threads = 0);
  /// Frees the build's scratch (48 bytes per point) once no rebuild is expected; queries and
  /// later builds keep working.
  void release_scratch();

  const OctreeGrid& grid() const { return grid_; }
  std::size_t num_input() const { return rank_.size(); }    ///< n given to build()
  std::size_t num_points() const { return order_.size(); }  ///< finite points indexed
  std::size_t num_cells() const { return cell_key_.size(); }

  // Points sorted by Morton key (stable: equal keys keep input order), structure of arrays.
  const std::vector<float>& sorted_x() const { return sx_; }
  const std::vector<float>& sorted_y() const { return sy_; }
  const std::vector<float>& sorted_z() const { return sz_; }
  const std::vector<std::uint64_t>& point_keys() const { return point_key_; }
  /// sorted slot -> input index
  const std::vector<std::uint32_t>& order() const { return order_; }
  /// input index -> sorted slot, kNone for an invalid point
  const std::vector<std::uint32_t>& rank() const { return rank_; }
  /// sorted slot -> index of its cell in the cell table
  const std::vector<std::uint32_t>& point_cell() const { return point_cell_; }

  // Cell table of non-empty cells, ascending key.
  const std::vector<std::uint64_t>& cell_keys() const { return cell_key_; }
  const std::vector<std::uint32_t>& cell_start() const { return cell_start_; }
  const std::vector<std::uint32_t>& cell_count() const { return cell_count_; }

  /// Morton key of the cell holding a position (clamped to the grid).
  std::uint64_t key_of(float x, float y, float z) const;
  /// Index in the cell table of a key, or kNone if that cell is empty.
  std::uint32_t find_cell(std::uint64_t key) const;

  /// Non-empty cells of the (2h+1)^3 block around the cell of a position, in canonical order:
  /// dz outermost, then dy, then dx, each from -h to +h. Appends cell-table indices to out.
  void block_cells(float x, float y, float z, int halfwidth, std::vector<std::uint32_t>& out) const;

  /// Sorted slots of every point q with |q - p|^2 <= r^2 (inclusive; p itself included when it
  /// is a point of the cloud), in canonical order: block cells as above, then sorted order
  /// within a cell. Distances use sf_dist2() of sf_morton.h. Appends to out.
  void ball(float x, float y, float z, float r, std::vector<std::uint32_t>& out) const;

  /// Sorted slots of every point in the (2h+1)^3 block of cells around the cell of p, in
  /// canonical order (the similarity candidates). Appends to out.
  void candidates(float x, float y, float z, int halfwidth, std::vector<std::uint32_t>& out) const;

  /// The block half-width that makes a ball of radius r lie inside the block: ceil(r / cell),
  /// r first enlarged by a tiny margin that covers float rounding of cell coordinates; 1 for
  /// any r up to the min_cell_edge given to build().
  int halfwidth_for(float r) const;

 private:
  template <class Fn>
  void for_each_cell_in(const std::uint32_t lo[3], const std::uint32_t hi[3], const Fn& fn) const;

  OctreeGrid grid_;
  std::vector<float> sx_, sy_, sz_;
  std::vector<std::uint64_t> point_key_;
  std::vector<std::uint32_t> order_, rank_, point_cell_;
  std::vector<std::uint64_t> cell_key_;
  std::vector<std::uint32_t> cell_start_, cell_count_;
  std::vector<std::uint32_t> coarse_start_;  // cell-table range of each cell of a coarser level
  int coarse_shift_ = 0;                     // key bits below that coarser level
  std::vector<OctreeSortRecord> sort_a_, sort_b_;  // build scratch, kept for cheap rebuilds
};

/// estimate_radius's default sample size and seed.
inline constexpr std::size_t kRadiusSample = 10000;
inline constexpr std::uint64_t kRadiusSeed = 0x5eed5eedULL;

/// The radius at which a ball holds k points on average (self included), from a fixed-seed
/// sample of up to `sample` finite points counted against the whole cloud. Deterministic,
/// whatever `threads` (0 = all hardware threads).
float estimate_radius(const float* x, const float* y, const float* z, std::size_t n, int k = 30,
                      std::size_t sample = kRadiusSample, std::uint64_t seed = kRadiusSeed,
                      int threads = 0);

/// The noise of the points the tree indexes (standard deviation, their length units): the
/// median dof-corrected residual of a quadric height fit over each point's 16 nearest (over a
/// fixed-stride sample of at most 20,000 points), read through a noisy plane's table so that
/// noise comparable to the spacing reads true (within 0.93-1.06 on the bench's 100k shapes at
/// 0.1-1 % noise; parts thinner than the spacing read high). What the bilateral smooth base's
/// automatic width is scaled from. `radius`: where the neighbour search starts (widened twice
/// at most, to 4 x; a point with fewer than 16 within that is left out). 0 for fewer than 16
/// points. Deterministic, whatever `threads` (0 = all hardware threads).
double estimate_noise(const Octree& tree, float radius, int threads = 0);

/// How much of the shape a smooth height field cannot describe: over a fixed-stride sample of at
/// most 5,000 of the points the tree indexes, a quadric height fit (6 terms, over the ball's PCA
/// plane) to the ball of 3 x `radius` about each point (at least 20 points); the share of those
/// balls whose dof-corrected residual exceeds 1.15 x the median one. Edges, corners, steps,
/// grooves and thin parts misfit: 0.13-0.47 on the bench's 100k cube, cylinder and plate, 0.016
/// and up on the PU-Net shapes; a sphere reads below 0.001, its balls misfitting only by the
/// residual's own spread. 1 when fewer than 100 balls were read or every residual is 0.
/// Deterministic, whatever `threads` (0 = all hardware threads).
double feature_share(const Octree& tree, float radius, int threads = 0);

/// Points the filters leave where they are: over a fixed-stride sample of at most 5,000 of the
/// points the tree indexes, the share whose ball of `radius` holds fewer than 4 points (itself
/// included; denoise then moves some onto their neighbours' plane). 0.001-0.03 on the data
/// folder's scans at k = 30 (Gaussian tails, stray returns), 0.09 on an RGB-D frame's far
/// pixels, 0.78 on an indoor ring scan whose density varies 80 times. Deterministic, whatever
/// `threads` (0 = all hardware threads).
double sparse_ball_share(const Octree& tree, float radius, int threads = 0);

/// What detect_thin_walls found.
struct ThinWalls {
  double fraction = 0.0;  ///< share of the balls read whose heights split into two sheets
  double gap = 0.0;       ///< median distance between the two sheets' mean heights there (units)
  std::size_t balls = 0;  ///< balls read (at least 10 points each)
};

/// Walls thinner than the ball: over a fixed-stride sample of at most 5,000 of the points the
/// tree indexes, the ball of `radius` about each (at least 10 points), its heights along the
/// ball's PCA normal split in two groups of at least 20 % each with the least within-group sum
/// of squares; the ball holds two sheets when the groups' separation (Ashman's D, sqrt(2) x
/// mean gap / sqrt(sum of the variances)) exceeds what one flat noisy sheet reaches in 2 % of
/// balls of its size, and 4 (that 2 % at 30 points). Smooth noisy surfaces read so in 2-5 % of
/// their balls; a cloud whose walls lie about 4.5 noise deviations apart within the ball in
/// about 20 %. Deterministic, whatever `threads` (0 = all hardware threads).
ThinWalls detect_thin_walls(const Octree& tree, float radius, int threads = 0);

/// What visibility_sides read: each point's side of the surface as seen from outside.
struct VisibilitySides {
  /// Per point, in the tree's sorted order: its ball's PCA normal, signed towards the views that
  /// see it (the sum of <n, d> over those views >= 0). On a closed surface it faces out, so the
  /// two sheets of a wall thinner than the ball face away from each other. Empty when the
  /// reading is under the min_decisive asked for.
  std::vector<float> x, y, z;
  /// Median over a fixed-stride sample of at most 10,000 points of |sum of <n, d>| / sum of
  /// |<n, d>| over 32 views that see each (0 for a point no view sees): 1 where a point is seen
  /// from one side only, about 0 where it is seen from both (an open sheet, a single scan). 0
  /// when nothing was read.
  double decisive = 0.0;
};

/// Sides of a closed surface read from outside, for points without oriented normals: 128
/// directions spread over the sphere (a Fibonacci lattice), each an orthographic view whose
/// pixels are 0.7 x `radius` wide; in each view a point is seen when it lies within 0.6 x
/// `radius` of the nearest point of its pixel (noise within a wall's gap keeps a sheet seen
/// from its own side). Wider clouds take wider pixels, at most about 4 M per view. The PCA
/// normal is fitted over the ball of `radius` (at least 3 points; else no side, zero normal).
/// The sides are computed only where `decisive` reaches min_decisive. Deterministic, whatever
/// `threads` (0 = all hardware threads).
VisibilitySides visibility_sides(const Octree& tree, float radius, double min_decisive,
                                 int threads = 0);

/// Mean nearest-neighbour spacing of a fixed-seed sample (for `simfilter info`).
float estimate_spacing(const float* x, const float* y, const float* z, std::size_t n,
                       std::size_t sample = 2000, std::uint64_t seed = 0x5eed5eedULL);

}  // namespace simfilter
