// thin_walls.cpp: detect_thin_walls, balls whose heights split into two separated sheets.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <simfilter/octree.hpp>

#include "common/median.hpp"
#include "common/plane_fit.hpp"
#include "sample_map.hpp"

namespace simfilter {

namespace {

constexpr std::size_t kMaxSample = 5000;  // balls per cloud: a share of 10 % read within 0.4 %
constexpr std::size_t kMinBall = 10;      // fewer points: no split worth reading
constexpr double kMinSide = 0.2;          // each sheet holds at least this share of the ball
constexpr std::size_t kSamplesPerWorker = 512;  // a ball of about 30 points per sample
// Separation of the two groups, sqrt(2) |mean gap| / sqrt(var1 + var2) (Ashman's D). The best
// two-group split of one Gaussian slab's heights reads high in small balls: the 98th
// percentile of D over flat noisy disks of m points (bench/quality/walls.py null) is kNullD98; a
// ball reads two sheets above it, and above kMinD however large the ball, since the heights of a
// curved patch read like a uniform distribution, D = 3.46. On the PU-Net shapes without thin
// parts (about 30 points per ball) 2-5 % of the balls read above 4; two sheets 4.5 noise
// deviations apart in 19 % (casting at 1 % noise).
constexpr double kNullD98[][2] = {{10, 6.50}, {12, 5.61}, {15, 5.14},
                                  {20, 4.51}, {25, 4.20}, {30, 3.96}};
constexpr double kMinD = 4.0;

double separated_above(std::size_t m) {
  constexpr std::size_t rows = sizeof(kNullD98) / sizeof(kNullD98[0]);
  const double x = static_cast<double>(m);
  for (std::size_t i = 1; i < rows; ++i)
    if (x < kNullD98[i][0]) {
      const double t = (x - kNullD98[i - 1][0]) / (kNullD98[i][0] - kNullD98[i - 1][0]);
      return std::max(kMinD, kNullD98[i - 1][1] + t * (kNullD98[i][1] - kNullD98[i - 1][1]));
    }
  return kMinD;
}

}  // namespace

ThinWalls detect_thin_walls(const Octree& tree, float radius, int threads) {
  ThinWalls out;
  const std::size_t n = tree.num_points();
  if (n < kMinBall) return out;
  const auto& X = tree.sorted_x();
  const auto& Y = tree.sorted_y();
  const auto& Z = tree.sorted_z();
  // Per ball read: the gap between its two sheets, or NaN where it holds one.
  const std::vector<double> split = octree_detail::map_balls<double, std::vector<double>>(
      tree, radius, kMaxSample, kMinBall, threads, kSamplesPerWorker,
      [&](std::size_t, const std::vector<std::uint32_t>& ball, std::vector<double>& h) -> double {
        const std::size_t m = ball.size();
        // Heights along the ball's PCA normal (about its centroid, in double: the heights are a
        // small fraction of the coordinates).
        const PlaneFit f = fit_plane(X, Y, Z, m, [&](std::size_t j) { return ball[j]; });
        h.clear();
        for (const std::uint32_t q : ball)
          h.push_back((Eigen::Vector3d(X[q], Y[q], Z[q]) - f.centroid).dot(f.normal));
        std::sort(h.begin(), h.end());
        // The two-group split of the sorted heights with the least within-group sum of squares
        // (prefix sums: every split point in O(1)).
        const auto lo = static_cast<std::size_t>(std::ceil(kMinSide * static_cast<double>(m)));
        if (lo < 1 || m < 2 * lo) return NAN;
        double sum = 0.0, sum2 = 0.0;
        for (const double v : h) sum += v, sum2 += v * v;
        double ls = 0.0, ls2 = 0.0, best = INFINITY, gap = 0.0, sep = 0.0;
        for (std::size_t j = 0; j + lo < m; ++j) {
          ls += h[j];
          ls2 += h[j] * h[j];
          const std::size_t nl = j + 1, nr = m - nl;
          if (nl < lo) continue;
          const double ml = ls / nl, mr = (sum - ls) / nr;
          const double wl = std::max(ls2 - nl * ml * ml, 0.0),
                       wr = std::max((sum2 - ls2) - nr * mr * mr, 0.0);
          if (wl + wr < best) {
            best = wl + wr;
            gap = mr - ml;
            const double var = wl / nl + wr / nr;
            sep = var > 0.0 ? std::sqrt(2.0) * gap / std::sqrt(var) : (gap > 0.0 ? INFINITY : 0.0);
          }
        }
        return sep > separated_above(m) ? gap : NAN;
      });
  const std::size_t read = split.size();
  std::vector<double> gaps;
  for (const double g : split)
    if (!std::isnan(g)) gaps.push_back(g);
  out.balls = read;
  if (read == 0) return out;
  out.fraction = static_cast<double>(gaps.size()) / static_cast<double>(read);
  out.gap = gaps.empty() ? 0.0 : median(gaps);
  return out;
}

}  // namespace simfilter
