// sample_map.hpp: one result per sampled point of a tree, computed on worker threads, in order.
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "octree_internal.hpp"

namespace simfilter::octree_detail {

/// fn(k, scratch) for k = 0, stride, 2 stride, ... below n, on up to `threads` workers (0 = all;
/// one worker per `min_per_worker` samples at most): the results that fn returns, in k order,
/// whatever the thread count. Each worker has a Scratch of its own, default-constructed.
template <class R, class Scratch, class F>
std::vector<R> map_samples(std::size_t n, std::size_t stride, int threads,
                           std::size_t min_per_worker, F&& fn) {
  const std::size_t count = stride > 0 ? (n + stride - 1) / stride : 0;
  const int workers = worker_count(threads, count, min_per_worker);
  std::vector<std::vector<R>> parts(static_cast<std::size_t>(workers));
  parallel_chunks(workers, count, [&](int t, std::size_t b, std::size_t e) {
    Scratch scratch;
    auto& out = parts[static_cast<std::size_t>(t)];
    for (std::size_t s = b; s < e; ++s)
      if (std::optional<R> r = fn(s * stride, scratch)) out.push_back(std::move(*r));
  });
  std::vector<R> all;
  for (auto& p : parts) all.insert(all.end(), p.begin(), p.end());
  return all;
}

/// map_samples over balls: the ball of radius r about each of at most max_sample points of the
/// tree (a fixed stride through its sorted order, so spread in space), and where it holds at
/// least min_ball points, fn(k, ball, scratch); the results in order.
template <class R, class Scratch, class F>
std::vector<R> map_balls(const Octree& tree, float r, std::size_t max_sample, std::size_t min_ball,
                         int threads, std::size_t min_per_worker, F&& fn) {
  const std::size_t n = tree.num_points();
  const auto& X = tree.sorted_x();
  const auto& Y = tree.sorted_y();
  const auto& Z = tree.sorted_z();
  struct Local {
    std::vector<std::uint32_t> ball;
    Scratch scratch;
  };
  return map_samples<R, Local>(n, (n + max_sample - 1) / max_sample, threads, min_per_worker,
                               [&](std::size_t k, Local& l) -> std::optional<R> {
                                 l.ball.clear();
                                 tree.ball(X[k], Y[k], Z[k], r, l.ball);
                                 if (l.ball.size() < min_ball) return std::nullopt;
                                 return fn(k, l.ball, l.scratch);
                               });
}

}  // namespace simfilter::octree_detail
