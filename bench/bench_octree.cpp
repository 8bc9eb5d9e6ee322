// bench_octree.cpp: octree build time and ball-query throughput at 1M and 5M points, with a plain
// std::sort of the same keys beside the build.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <random>
#include <simfilter/octree.hpp>
#include <string>
#include <vector>

#include "common/sf_morton.h"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// CPU time of the calling thread: unlike wall time, barely affected by other load on a shared
// machine, so single-threaded ratios stay meaningful there.
double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// A surface-like cloud: a unit sphere and a wavy sheet under it, with noise of 0.2% of the
// radius, in random order (fixed seed).
struct Cloud {
  std::vector<float> x, y, z;
};

Cloud surface_cloud(std::size_t n, std::uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  Cloud c;
  c.x.resize(n);
  c.y.resize(n);
  c.z.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    double p[3];
    if (i % 4 != 3) {  // sphere, 3/4 of the points
      double len = 0.0;
      do {
        for (double& v : p) v = g(rng);
        len = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
      } while (len < 1e-9);
      for (double& v : p) v /= len;
    } else {  // sheet z = -1.3 + 0.1 sin(3x) cos(2y) over [-1.5, 1.5]^2
      p[0] = 1.5 * u(rng);
      p[1] = 1.5 * u(rng);
      p[2] = -1.3 + 0.1 * std::sin(3.0 * p[0]) * std::cos(2.0 * p[1]);
    }
    c.x[i] = static_cast<float>(p[0] + 0.002 * g(rng));
    c.y[i] = static_cast<float>(p[1] + 0.002 * g(rng));
    c.z[i] = static_cast<float>(p[2] + 0.002 * g(rng));
  }
  return c;
}

void run(std::size_t n, int reps, std::size_t queries) {
  const std::uint32_t seed = 20121;
  const Cloud c = surface_cloud(n, seed);
  const auto t_est = Clock::now();
  const float r = simfilter::estimate_radius(c.x.data(), c.y.data(), c.z.data(), n, 30);
  const double est_s = seconds_since(t_est);

  simfilter::Octree oct;
  std::vector<double> b1, b2, sorts, b1_cpu, sorts_cpu, qs_cpu;
  oct.build(c.x.data(), c.y.data(), c.z.data(), n, r, 1);  // first build allocates; not timed
  for (int rep = 0; rep < reps; ++rep) {
    auto t0 = Clock::now();
    double c0 = thread_cpu_seconds();
    oct.build(c.x.data(), c.y.data(), c.z.data(), n, r, 1);
    b1.push_back(seconds_since(t0));
    b1_cpu.push_back(thread_cpu_seconds() - c0);
    t0 = Clock::now();
    oct.build(c.x.data(), c.y.data(), c.z.data(), n, r, 2);
    b2.push_back(seconds_since(t0));
  }
  // Baseline: the same keys, in input order, sorted by std::sort (keys only, one thread).
  std::vector<std::uint64_t> keys(n), work(n);
  for (std::size_t i = 0; i < n; ++i) keys[i] = oct.key_of(c.x[i], c.y[i], c.z[i]);
  for (int rep = 0; rep < reps; ++rep) {
    std::memcpy(work.data(), keys.data(), n * sizeof(std::uint64_t));
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_seconds();
    std::sort(work.begin(), work.end());
    sorts.push_back(seconds_since(t0));
    sorts_cpu.push_back(thread_cpu_seconds() - c0);
  }
  std::uint32_t largest = 0;
  for (std::uint32_t cnt : oct.cell_count()) largest = std::max(largest, cnt);

  // Ball queries at `queries` points spread evenly over the sorted order, one thread.
  const std::size_t step = std::max<std::size_t>(1, oct.num_points() / queries);
  std::vector<double> qs;
  std::vector<std::uint32_t> ball;
  ball.reserve(1024);
  std::size_t found = 0, asked = 0;
  for (int rep = 0; rep < std::max(1, reps / 2); ++rep) {
    found = asked = 0;
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_seconds();
    for (std::size_t s = 0; s < oct.num_points(); s += step) {
      ball.clear();
      oct.ball(oct.sorted_x()[s], oct.sorted_y()[s], oct.sorted_z()[s], r, ball);
      found += ball.size();
      ++asked;
    }
    qs.push_back(seconds_since(t0));
    qs_cpu.push_back(thread_cpu_seconds() - c0);
  }
  const double m1 = median(b1), m2 = median(b2), ms = median(sorts), mq = median(qs);
  const double c1 = median(b1_cpu), cs = median(sorts_cpu), cq = median(qs_cpu);
  const double per = 1e9 / static_cast<double>(n);
  std::printf("n=%zu seed=%u r=%.5g level=%d cells=%zu largest_cell=%u (estimate_radius %.3f s)\n",
              n, seed, static_cast<double>(r), oct.grid().level, oct.num_cells(), largest, est_s);
  std::printf("  %-26s %9s %10s   %9s %10s\n", "", "wall ms", "ns/point", "cpu ms", "ns/point");
  std::printf("  %-26s %9.2f %10.2f   %9.2f %10.2f\n", "build, 1 thread", m1 * 1e3, m1 * per,
              c1 * 1e3, c1 * per);
  std::printf("  %-26s %9.2f %10.2f\n", "build, 2 threads", m2 * 1e3, m2 * per);
  std::printf("  %-26s %9.2f %10.2f   %9.2f %10.2f\n", "std::sort of the keys", ms * 1e3, ms * per,
              cs * 1e3, cs * per);
  std::printf("  build / std::sort: %.2f (2 threads, wall), %.2f (1 thread, cpu)\n", m2 / ms,
              c1 / cs);
  std::printf(
      "  ball queries: %zu, mean %.2f points: %.1f ns/query wall (%.3f M/s), %.1f ns/query cpu\n",
      asked, static_cast<double>(found) / static_cast<double>(asked),
      mq * 1e9 / static_cast<double>(asked), static_cast<double>(asked) / mq * 1e-6,
      cq * 1e9 / static_cast<double>(asked));
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  // Usage: bench_octree [repetitions=5] [sizes in millions...=1 5]
  const int reps = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
  std::vector<double> sizes;
  for (int i = 2; i < argc; ++i) sizes.push_back(std::atof(argv[i]));
  if (sizes.empty()) sizes = {1.0, 5.0};
  std::printf("octree benchmark: median of %d runs; queries 500000 per size\n", reps);
  for (double m : sizes) run(static_cast<std::size_t>(m * 1e6), reps, 500000);
  return 0;
}
