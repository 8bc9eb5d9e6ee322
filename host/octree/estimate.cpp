// estimate.cpp: automatic scale (radius holding k points on average) and mean point spacing.
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <optional>
#include <simfilter/octree.hpp>

#include "common/sf_geom.h"
#include "common/sf_morton.h"
#include "sample_map.hpp"

namespace simfilter {

namespace {

// Ball queries per worker thread at least (about 0.5 us each): fewer are not worth a thread.
constexpr std::size_t kSamplesPerWorker = 1024;

bool finite3(const float* x, const float* y, const float* z, std::size_t i) {
  return std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]);
}

// splitmix64: a fixed, portable generator so the sample is the same everywhere.
std::uint64_t next_random(std::uint64_t& state) {
  std::uint64_t v = (state += 0x9e3779b97f4a7c15ULL);
  v = (v ^ (v >> 30)) * 0xbf58476d1ce4e5b9ULL;
  v = (v ^ (v >> 27)) * 0x94d049bb133111ebULL;
  return v ^ (v >> 31);
}

// Input indices of up to `sample` finite points drawn without replacement (all of them when
// there are fewer), by a partial Fisher-Yates shuffle with a fixed seed.
std::vector<std::uint32_t> draw_sample(const float* x, const float* y, const float* z,
                                       std::size_t n, std::size_t sample, std::uint64_t seed) {
  std::vector<std::uint32_t> idx;
  idx.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    if (finite3(x, y, z, i)) idx.push_back(static_cast<std::uint32_t>(i));
  if (idx.size() <= sample) return idx;
  std::uint64_t state = seed;
  for (std::size_t i = 0; i < sample; ++i) {
    const std::size_t j = i + static_cast<std::size_t>(next_random(state) % (idx.size() - i));
    std::swap(idx[i], idx[j]);
  }
  idx.resize(sample);
  return idx;
}

// Largest extent and diagonal of the finite points' bounding box.
void box_size(const float* x, const float* y, const float* z, std::size_t n, double* extent,
              double* diagonal) {
  double lo[3] = {DBL_MAX, DBL_MAX, DBL_MAX}, hi[3] = {-DBL_MAX, -DBL_MAX, -DBL_MAX};
  bool any = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite3(x, y, z, i)) continue;
    any = true;
    const double p[3] = {x[i], y[i], z[i]};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  }
  *extent = 0.0;
  *diagonal = 0.0;
  if (!any) return;
  for (int a = 0; a < 3; ++a) {
    *extent = std::max(*extent, hi[a] - lo[a]);
    *diagonal += (hi[a] - lo[a]) * (hi[a] - lo[a]);
  }
  *diagonal = std::sqrt(*diagonal);
}

// fn(i, ball) for each sample point i and its ball of radius r (any r: the ball query visits
// the cells its box touches), on up to `threads` workers (octree_detail::map_samples): fn's
// results in sample order.
template <class R, class Fn>
std::vector<R> map_sample_balls(const Octree& oct, const float* x, const float* y, const float* z,
                                const std::vector<std::uint32_t>& sample, float r, int threads,
                                Fn&& fn) {
  return octree_detail::map_samples<R, std::vector<std::uint32_t>>(
      sample.size(), 1, threads, kSamplesPerWorker,
      [&](std::size_t j, std::vector<std::uint32_t>& ball) -> std::optional<R> {
        const std::uint32_t i = sample[j];
        ball.clear();
        oct.ball(x[i], y[i], z[i], r, ball);
        return fn(i, ball);
      });
}

// The squared distance from each sample point to every point of its ball of radius r.
std::vector<float> ball_distances(const Octree& oct, const float* x, const float* y, const float* z,
                                  const std::vector<std::uint32_t>& sample, float r, int threads) {
  const auto& sx = oct.sorted_x();
  const auto& sy = oct.sorted_y();
  const auto& sz = oct.sorted_z();
  const auto per = map_sample_balls<std::vector<float>>(
      oct, x, y, z, sample, r, threads,
      [&](std::uint32_t i, const std::vector<std::uint32_t>& ball) {
        std::vector<float> d2(ball.size());
        for (std::size_t j = 0; j < ball.size(); ++j)
          d2[j] = sf_dist2(x[i], y[i], z[i], sx[ball[j]], sy[ball[j]], sz[ball[j]]);
        return d2;
      });
  std::vector<float> all;
  for (const auto& d : per) all.insert(all.end(), d.begin(), d.end());
  return all;
}

// How many points the balls of radius r about the sample points hold together: an integer
// sum, the same on any number of workers.
std::uint64_t ball_total(const Octree& oct, const float* x, const float* y, const float* z,
                         const std::vector<std::uint32_t>& sample, float r, int threads) {
  std::uint64_t total = 0;
  for (const std::uint64_t m : map_sample_balls<std::uint64_t>(
           oct, x, y, z, sample, r, threads,
           [](std::uint32_t, const std::vector<std::uint32_t>& ball) { return ball.size(); }))
    total += m;
  return total;
}

float float_from_bits(std::uint32_t b) {
  float f;
  std::memcpy(&f, &b, sizeof f);
  return f;
}
std::uint32_t bits_of(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, sizeof b);
  return b;
}

}  // namespace

float estimate_radius(const float* x, const float* y, const float* z, std::size_t n, int k,
                      std::size_t sample, std::uint64_t seed, int threads) {
  std::vector<std::uint32_t> pick = draw_sample(x, y, z, n, std::max<std::size_t>(1, sample), seed);
  std::size_t valid = 0;
  for (std::size_t i = 0; i < n; ++i) valid += finite3(x, y, z, i) ? 1 : 0;
  if (valid == 0 || k <= 1) return 0.f;
  double extent = 0.0, diagonal = 0.0;
  box_size(x, y, z, n, &extent, &diagonal);
  if (static_cast<std::size_t>(k) >= valid) {
    // Every ball holds the whole cloud: the smallest radius that covers the box.
    float r = static_cast<float>(diagonal);
    while (static_cast<double>(r) * r < diagonal * diagonal * (1.0 + 1e-6))
      r = std::nextafter(r, FLT_MAX);
    return r;
  }
  const std::uint64_t target = static_cast<std::uint64_t>(k) * pick.size();

  // Bracket: find r whose total sample ball count is >= target but not hugely so, by doubling
  // and halving from a surface-density guess. Queries work at any radius, so the octree is
  // rebuilt only when r strays far from the cell edge it was built for (cost, not correctness).
  float r =
      static_cast<float>(extent * std::sqrt(static_cast<double>(k) / static_cast<double>(valid)));
  if (!(r > 0.f)) r = static_cast<float>(std::max(extent, 1.0));
  Octree oct;
  float built = -1.f, below = 0.f;
  bool have_below = false;
  std::uint64_t halved_from = 0;  // total before the last halving, 0 if the last step was not one
  std::uint64_t total = 0;
  for (int iter = 0; iter < 256; ++iter) {
    if (r > 4.f * built || r < 0.25f * built) {
      oct.build(x, y, z, n, r);
      built = r;
    }
    total = ball_total(oct, x, y, z, pick, r, threads);
    if (total < target) {
      have_below = true;
      below = r;
      r *= 2.f;
      halved_from = 0;
    } else if (total > 8 * target && (!have_below || 0.5f * r > below) && total != halved_from) {
      // A halving that leaves every ball as it was means the balls are clusters of coincident
      // points (e.g. a file of a few distinct normals): stop, smaller radii change nothing.
      halved_from = total;
      r *= 0.5f;
    } else {
      break;
    }
  }
  // Keep the exact pass below bounded on such clusters: fewer sample points, same definition.
  const std::uint64_t budget = 64 * target;
  if (total > budget)
    pick.resize(
        std::max<std::size_t>(1, static_cast<std::size_t>(pick.size() * (budget / 2) / total)));
  const std::uint64_t target_exact = static_cast<std::uint64_t>(k) * pick.size();

  // The smallest float radius whose sample balls hold target_exact points together: the
  // target_exact-th smallest squared distance within r decides it, so one selection (not a
  // sort) finds it, then bisection on the radius for the first float whose square reaches it.
  std::vector<float> d2s = ball_distances(oct, x, y, z, pick, r, threads);
  if (d2s.size() < target_exact) return r;  // a thinned cluster sample short of k: r stands
  const auto nth = d2s.begin() + static_cast<std::ptrdiff_t>(target_exact - 1);
  std::nth_element(d2s.begin(), nth, d2s.end());
  const float need = *nth;
  auto reaches_k = [&](float rr) { return rr * rr >= need; };
  // Non-negative floats are ordered like their bit patterns, so bisect on the bits.
  std::uint32_t lo = 0, hi = bits_of(r);
  if (reaches_k(0.f)) return 0.f;
  while (hi - lo > 1) {
    const std::uint32_t mid = lo + (hi - lo) / 2;
    if (reaches_k(float_from_bits(mid)))
      hi = mid;
    else
      lo = mid;
  }
  return float_from_bits(hi);
}

float estimate_spacing(const float* x, const float* y, const float* z, std::size_t n,
                       std::size_t sample, std::uint64_t seed) {
  const std::vector<std::uint32_t> pick =
      draw_sample(x, y, z, n, std::max<std::size_t>(1, sample), seed);
  std::size_t valid = 0;
  for (std::size_t i = 0; i < n; ++i) valid += finite3(x, y, z, i) ? 1 : 0;
  if (valid < 2) return 0.f;
  double extent = 0.0, diagonal = 0.0;
  box_size(x, y, z, n, &extent, &diagonal);
  if (!(extent > 0.0)) return 0.f;
  // Cells about twice the spacing of a surface sample; the search widens where they are empty.
  Octree oct;
  oct.build(x, y, z, n, static_cast<float>(2.0 * extent / std::sqrt(static_cast<double>(valid))));
  const auto& sx = oct.sorted_x();
  const auto& sy = oct.sorted_y();
  const auto& sz = oct.sorted_z();
  const int dim = static_cast<int>(oct.grid().dim);
  std::vector<std::uint32_t> cells;
  double sum = 0.0;
  for (const std::uint32_t i : pick) {
    const std::uint32_t self = oct.rank()[i];
    float best = FLT_MAX;
    for (int w = 1;; w *= 2) {
      cells.clear();
      oct.block_cells(x[i], y[i], z[i], w, cells);
      for (const std::uint32_t c : cells) {
        const std::uint32_t b = oct.cell_start()[c], e = b + oct.cell_count()[c];
        for (std::uint32_t s = b; s < e; ++s)
          if (s != self) best = std::min(best, sf_dist2(x[i], y[i], z[i], sx[s], sy[s], sz[s]));
      }
      // Exact once every point closer than the best found lies inside the block searched.
      if ((best < FLT_MAX && oct.halfwidth_for(std::sqrt(best)) <= w) || w >= dim) break;
    }
    sum += std::sqrt(static_cast<double>(best));
  }
  return static_cast<float>(sum / static_cast<double>(pick.size()));
}

double sparse_ball_share(const Octree& tree, float radius, int threads) {
  constexpr std::size_t kMaxSample = 5000;
  if (tree.num_points() == 0 || !(radius > 0.f)) return 0.0;
  const std::vector<int> sparse =
      octree_detail::map_balls<int, int>(tree, radius, kMaxSample, 0, threads, kSamplesPerWorker,
                                         [](std::size_t, const std::vector<std::uint32_t>& ball,
                                            int&) { return ball.size() < SF_MIN_BALL ? 1 : 0; });
  if (sparse.empty()) return 0.0;
  std::size_t count = 0;
  for (const int v : sparse) count += static_cast<std::size_t>(v);
  return static_cast<double>(count) / static_cast<double>(sparse.size());
}

}  // namespace simfilter
