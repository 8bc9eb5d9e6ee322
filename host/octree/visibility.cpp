// visibility.cpp: visibility_sides, each point's side of a closed surface read from 128 views.
#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <memory>
#include <numeric>
#include <simfilter/octree.hpp>

#include "common/median.hpp"
#include "common/plane_fit.hpp"
#include "octree_internal.hpp"

namespace simfilter {

namespace {

// bench/quality, "Sides read from visibility": on PU-Net 5k, 0.6-0.8 x the radius for the pixel
// and 0.5-0.7 x for the depth a point may lie behind its pixel's nearest all win 60 of 60 cells;
// a narrower depth loses sheets to their own noise, a wider one sees the far sheet of a wall.
constexpr int kViews = 128;
constexpr double kPixelRadii = 0.7;
constexpr double kSeenRadii = 0.6;
constexpr std::size_t kMaxPixels = std::size_t{1} << 22;  // per view: 16 MB of depths at most
constexpr std::size_t kPointsPerWorker = 4096;
constexpr std::size_t kReadSample = 10000;  // points whose decisiveness is the reading
constexpr int kReadViews = 32;              // and its views: an open scan pays for these alone

// Floats as unsigned integers in the same order (an atomic max on depths); 0 stays below every
// float, so it marks an empty pixel.
std::uint32_t ordered(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}

float from_ordered(std::uint32_t u) {
  u = (u & 0x80000000u) ? (u & 0x7fffffffu) : ~u;
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

void clear_all(std::atomic<std::uint32_t>* grid, std::size_t cells) {
  for (std::size_t c = 0; c < cells; ++c) grid[c].store(0u, std::memory_order_relaxed);
}

// The i-th of n directions of a Fibonacci lattice on the unit sphere.
Eigen::Vector3d lattice_direction(int i, int n) {
  const double z = 1.0 - 2.0 * (i + 0.5) / n;
  const double rr = std::sqrt(std::max(0.0, 1.0 - z * z));
  constexpr double kPi = 3.14159265358979323846;
  const double phi = kPi * (1.0 + std::sqrt(5.0)) * (i + 0.5);
  return {rr * std::cos(phi), rr * std::sin(phi), z};
}

}  // namespace

VisibilitySides visibility_sides(const Octree& tree, float radius, double min_decisive,
                                 int threads) {
  VisibilitySides out;
  const std::size_t n = tree.num_points();
  if (n == 0 || !(radius > 0.f)) return out;
  const auto& X = tree.sorted_x();
  const auto& Y = tree.sorted_y();
  const auto& Z = tree.sorted_z();
  const int workers = octree_detail::worker_count(threads, n, kPointsPerWorker);

  // Views about the bounding box's centre; the box's half diagonal bounds every projection.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d p(X[k], Y[k], Z[k]);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const double half = std::max(0.5 * (hi - lo).norm(), static_cast<double>(radius));
  const double pixel = std::max(kPixelRadii * radius, 2.0 * half / std::sqrt(double(kMaxPixels)));
  const auto side = static_cast<std::size_t>(std::floor(2.0 * half / pixel)) + 1;
  const float seen = static_cast<float>(kSeenRadii * radius);
  std::unique_ptr<std::atomic<std::uint32_t>[]> front(new std::atomic<std::uint32_t>[side * side]);
  std::vector<std::uint32_t> at(n);
  std::vector<float> depth(n);
  // Empty pixels for the next view: the pixels the points fell in, or the whole grid when that
  // is smaller (on a wide cloud the grid can hold many more pixels than points).
  auto clear = [&] {
    if (side * side <= n)
      octree_detail::parallel_chunks(workers, side * side, [&](int, std::size_t s, std::size_t e) {
        for (std::size_t c = s; c < e; ++c) front[c].store(0u, std::memory_order_relaxed);
      });
    else
      octree_detail::parallel_chunks(workers, n, [&](int, std::size_t s, std::size_t e) {
        for (std::size_t k = s; k < e; ++k) front[at[k]].store(0u, std::memory_order_relaxed);
      });
  };
  clear_all(front.get(), side * side);
  // Positions about the centre and pixel coordinates in float, as the points are.
  const Eigen::Vector3f cf = centre.cast<float>();
  const float inv_pixel = static_cast<float>(1.0 / pixel), shift = static_cast<float>(half / pixel);
  const auto last = static_cast<std::ptrdiff_t>(side) - 1;
  auto cell = [&](float c) {
    const auto i = static_cast<std::ptrdiff_t>(std::floor(c * inv_pixel + shift));
    return static_cast<std::size_t>(std::clamp<std::ptrdiff_t>(i, 0, last));
  };

  // The votes of the points `voters` (tree slots), with their normals: per view, each pixel's
  // nearest point towards the viewer (the largest depth along d; a max does not depend on the
  // order the workers reach it in), then each voter's <n, d> where it lies within `seen` of
  // it, summed in view order.
  auto cast = [&](const std::vector<std::uint32_t>& voters, const std::vector<Eigen::Vector3f>& nrm,
                  std::vector<double>& vote, std::vector<double>& weight, int views) {
    vote.assign(voters.size(), 0.0);
    weight.assign(voters.size(), 0.0);
    const int vw = octree_detail::worker_count(threads, voters.size(), kPointsPerWorker);
    for (int view = 0; view < views; ++view) {
      const Eigen::Vector3d d = lattice_direction(view, views);
      const Eigen::Vector3d a =
          d.cross(std::abs(d.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
              .normalized();
      const Eigen::Vector3d b = d.cross(a);
      const Eigen::Vector3f af = a.cast<float>(), bf = b.cast<float>(), df = d.cast<float>();
      octree_detail::parallel_chunks(workers, n, [&](int, std::size_t s, std::size_t e) {
        for (std::size_t k = s; k < e; ++k) {
          const Eigen::Vector3f p(X[k] - cf.x(), Y[k] - cf.y(), Z[k] - cf.z());
          at[k] = static_cast<std::uint32_t>(cell(p.dot(af)) * side + cell(p.dot(bf)));
          depth[k] = p.dot(df);
          const std::uint32_t key = ordered(depth[k]);
          std::atomic<std::uint32_t>& f = front[at[k]];
          std::uint32_t cur = f.load(std::memory_order_relaxed);
          while (cur < key && !f.compare_exchange_weak(cur, key, std::memory_order_relaxed)) {
          }
        }
      });
      octree_detail::parallel_chunks(vw, voters.size(), [&](int, std::size_t s, std::size_t e) {
        for (std::size_t j = s; j < e; ++j) {
          const std::uint32_t k = voters[j];
          const float nearest = from_ordered(front[at[k]].load(std::memory_order_relaxed));
          if (!(depth[k] >= nearest - seen)) continue;
          const double nd = nrm[j].dot(df);
          vote[j] += nd;
          weight[j] += std::abs(nd);
        }
      });
      clear();
    }
  };
  // Each voter's ball PCA normal (zero for a ball of fewer than 3 points).
  auto normals = [&](const std::vector<std::uint32_t>& voters) {
    std::vector<Eigen::Vector3f> nrm(voters.size(), Eigen::Vector3f::Zero());
    const int vw = octree_detail::worker_count(threads, voters.size(), kPointsPerWorker);
    octree_detail::parallel_chunks(vw, voters.size(), [&](int, std::size_t s, std::size_t e) {
      std::vector<std::uint32_t> ball;
      for (std::size_t j = s; j < e; ++j) {
        const std::uint32_t k = voters[j];
        ball.clear();
        tree.ball(X[k], Y[k], Z[k], radius, ball);
        if (ball.size() < 3) continue;
        nrm[j] = fit_plane(
                     X, Y, Z, ball.size(), [&](std::size_t i) { return ball[i]; },
                     Eigen::Vector3d(X[k], Y[k], Z[k]))
                     .normal.cast<float>();
      }
    });
    return nrm;
  };
  auto decisiveness = [](const std::vector<double>& vote, const std::vector<double>& weight) {
    std::vector<double> dec(vote.size());
    for (std::size_t j = 0; j < vote.size(); ++j)
      dec[j] = weight[j] > 0.0 ? std::abs(vote[j]) / weight[j] : 0.0;
    return median(dec);
  };

  // The reading first, over a fixed-stride sample and fewer views: an open scan, which does not
  // take the sides, pays for no more.
  const std::size_t stride = (n + kReadSample - 1) / kReadSample;
  std::vector<std::uint32_t> voters;
  for (std::size_t k = 0; k < n; k += stride) voters.push_back(static_cast<std::uint32_t>(k));
  std::vector<Eigen::Vector3f> nrm = normals(voters);
  std::vector<double> vote, weight;
  cast(voters, nrm, vote, weight, kReadViews);
  out.decisive = decisiveness(vote, weight);
  if (!(out.decisive >= min_decisive)) return out;
  if (stride > 1) {
    voters.resize(n);
    std::iota(voters.begin(), voters.end(), 0u);
    nrm = normals(voters);
  }
  cast(voters, nrm, vote, weight, kViews);
  out.x.resize(n);
  out.y.resize(n);
  out.z.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const float s = vote[k] >= 0.0 ? 1.f : -1.f;
    out.x[k] = s * nrm[k].x();
    out.y[k] = s * nrm[k].y();
    out.z[k] = s * nrm[k].z();
  }
  return out;
}

}  // namespace simfilter
