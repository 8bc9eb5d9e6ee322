// noise_estimate.cpp: estimate_noise, local quadric fits read through a noisy plane's table.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <optional>
#include <simfilter/octree.hpp>
#include <utility>

#include "common/median.hpp"
#include "common/quadric_fit.hpp"
#include "common/sf_morton.h"
#include "sample_map.hpp"

namespace simfilter {

namespace {

constexpr int kFitNeighbors = 16;                // the point and its 15 nearest
constexpr std::size_t kMaxSample = 20000;        // fits per cloud: the estimate is one number
constexpr int kMaxGrowth = 2;                    // the neighbour search stops at 4 x the radius
constexpr std::size_t kSamplesPerWorker = 1024;  // a 16-point fit per sample: light

// One quadric fit on a noisy plane, sigma / rho16 against the median residual / rho16 (rho16:
// median distance to the 16th nearest point; bench/quality/noise_estimators.py plane).
// The residual reads 0.96 of the noise while the noise is small against the spacing, and less
// once the 16 nearest points thin out across the noise slab; the table undoes that. Beyond its
// last row it is nearly flat (0.342 -> 0.357 from 0.84 to 1.34): the reading is clamped there.
constexpr double kPlaneTable[][2] = {{0.0, 0.0},       {0.0324, 0.0313}, {0.0648, 0.0629},
                                     {0.1278, 0.1219}, {0.2439, 0.2173}, {0.3465, 0.2754},
                                     {0.4342, 0.3028}, {0.5137, 0.3164}, {0.6193, 0.3298},
                                     {0.7206, 0.3381}, {0.8427, 0.3424}};

double through_table(double reading) {
  constexpr std::size_t rows = sizeof(kPlaneTable) / sizeof(kPlaneTable[0]);
  if (reading >= kPlaneTable[rows - 1][1]) return kPlaneTable[rows - 1][0];
  for (std::size_t i = 1; i < rows; ++i)
    if (reading < kPlaneTable[i][1]) {
      const double t =
          (reading - kPlaneTable[i - 1][1]) / (kPlaneTable[i][1] - kPlaneTable[i - 1][1]);
      return kPlaneTable[i - 1][0] + t * (kPlaneTable[i][0] - kPlaneTable[i - 1][0]);
    }
  return kPlaneTable[rows - 1][0];
}

}  // namespace

double estimate_noise(const Octree& tree, float radius, int threads) {
  const std::size_t n = tree.num_points();
  if (n < static_cast<std::size_t>(kFitNeighbors)) return 0.0;
  const auto& X = tree.sorted_x();
  const auto& Y = tree.sorted_y();
  const auto& Z = tree.sorted_z();
  const std::size_t stride = (n + kMaxSample - 1) / kMaxSample;  // sorted order: spread in space
  struct Scratch {
    std::vector<std::uint32_t> ball;
    std::vector<std::pair<float, std::uint32_t>> near;
  };
  // (reach, residual) per point fitted
  const auto fits = octree_detail::map_samples<std::pair<double, double>, Scratch>(
      n, stride, threads, kSamplesPerWorker,
      [&](std::size_t k, Scratch& s) -> std::optional<std::pair<double, double>> {
        // The 16 nearest: the ball at the filter's radius, widened twice at most. A point that
        // needs more is an outlier or lies in a gap, and a ball many cells wide would cost more
        // than every other fit (a scan whose points stack in clusters far apart: minutes).
        float r = radius;
        for (int grow = 0; grow <= kMaxGrowth; ++grow, r *= 2.f) {
          s.ball.clear();
          tree.ball(X[k], Y[k], Z[k], r, s.ball);
          if (s.ball.size() >= static_cast<std::size_t>(kFitNeighbors)) break;
        }
        if (s.ball.size() < static_cast<std::size_t>(kFitNeighbors)) return std::nullopt;
        s.near.clear();
        for (const std::uint32_t q : s.ball)
          s.near.emplace_back(sf_dist2(X[k], Y[k], Z[k], X[q], Y[q], Z[q]), q);
        std::partial_sort(s.near.begin(), s.near.begin() + kFitNeighbors,
                          s.near.end());  // ties: slot
        const double reach = std::sqrt(static_cast<double>(s.near[kFitNeighbors - 1].first));
        if (!(reach > 0.0)) return std::pair{reach, 0.0};  // 16 copies of one point: no noise
        // Offsets in units of the reach, so that the fit's ridge is relative whatever the units.
        Eigen::Matrix<double, kFitNeighbors, 3> d;
        for (int j = 0; j < kFitNeighbors; ++j) {
          const std::uint32_t q = s.near[j].second;
          d.row(j) << double(X[q]) - X[k], double(Y[q]) - Y[k], double(Z[q]) - Z[k];
        }
        d /= reach;
        // Height over the PCA frame, relative to the point itself (dof left: 16 - 6).
        return std::pair{reach, reach * quadric_residual(d)};
      });
  std::vector<double> residual, rho;
  for (const auto& [reach, res] : fits) rho.push_back(reach), residual.push_back(res);
  const double spacing = median(rho);
  if (!(spacing > 0.0)) return 0.0;
  return through_table(median(residual) / spacing) * spacing;
}

}  // namespace simfilter
