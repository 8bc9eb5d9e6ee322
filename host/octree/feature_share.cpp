// feature_share.cpp: feature_share, the share of wide balls that a quadric height field misfits.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <simfilter/octree.hpp>

#include "common/median.hpp"
#include "common/quadric_fit.hpp"
#include "sample_map.hpp"

namespace simfilter {

namespace {

constexpr std::size_t kMaxSample = 5000;  // balls per cloud: a share of 0.5 % read from 25 balls
constexpr std::size_t kMinBall = 20;      // the fit has 6 terms: at least 14 residual dof
constexpr std::size_t kMinRead = 100;     // fewer balls read: too few to call a cloud smooth
constexpr float kBallRadii = 3.0f;        // ball radius, in filter radii (about 9 x k points)
// A ball misfits above this x the median residual. Where the quadric fits everywhere the
// residual is the noise, read from about 270 points at k = 30: its relative spread is about
// 1 / sqrt(2 x 264) = 4.4 %, so 1.15 is 3.4 deviations, crossed by about 0.03 % of the balls.
constexpr double kMisfit = 1.15;
constexpr std::size_t kSamplesPerWorker = 256;  // a ball of about 270 points per sample

}  // namespace

double feature_share(const Octree& tree, float radius, int threads) {
  const std::size_t n = tree.num_points();
  if (n < kMinBall || !(radius > 0.f)) return 1.0;
  const auto& X = tree.sorted_x();
  const auto& Y = tree.sorted_y();
  const auto& Z = tree.sorted_z();
  const float r = kBallRadii * radius;
  const std::vector<double> residual = octree_detail::map_balls<double, Eigen::MatrixXd>(
      tree, r, kMaxSample, kMinBall, threads, kSamplesPerWorker,
      [&](std::size_t k, const std::vector<std::uint32_t>& ball, Eigen::MatrixXd& d) {
        // Offsets from the ball's centre in units of its radius (double: the heights are a
        // small fraction of the coordinates; unit scale keeps the normal equations well
        // conditioned).
        const std::size_t m = ball.size();
        d.resize(static_cast<Eigen::Index>(m), 3);
        for (std::size_t j = 0; j < m; ++j) {
          const std::uint32_t q = ball[j];
          d.row(static_cast<Eigen::Index>(j)) << double(X[q]) - X[k], double(Y[q]) - Y[k],
              double(Z[q]) - Z[k];
        }
        d /= static_cast<double>(r);
        return quadric_residual(d);
      });
  if (residual.size() < kMinRead) return 1.0;
  std::vector<double> sorted = residual;
  const double mid = median(sorted);
  if (!(mid > 0.0)) return 1.0;  // noise-free and flat: no width to widen
  std::size_t off = 0;
  for (const double e : residual) off += e > kMisfit * mid ? 1 : 0;
  return static_cast<double>(off) / static_cast<double>(residual.size());
}

}  // namespace simfilter
