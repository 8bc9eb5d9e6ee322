// bench_opencl.cpp: the whole filter on the OpenCL backend against the reference backend on the
// same cloud, same machine, same run: per-stage wall and device times and the speed ratio.
//
// Usage: bench_opencl [--repeat N] [cloud.xyz|cloud.ply ...] (default: a noisy cube of 100k
// points). After one OpenCL run that opens the device and compiles the kernels, N reference and
// N OpenCL runs alternate (a shared, noisy machine drifts alike for both); medians are reported.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <random>
#include <simfilter/cloud.hpp>
#include <simfilter/denoise.hpp>
#include <simfilter/io.hpp>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

// Points on the surface of the unit cube with Gaussian noise of 0.5% of the diagonal.
simfilter::PointCloud noisy_cube(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::uniform_int_distribution<int> face(0, 5);
  std::normal_distribution<double> g(0.0, 0.005 * std::sqrt(3.0));
  std::vector<double> x(n), y(n), z(n);
  for (std::size_t i = 0; i < n; ++i) {
    double p[3] = {u(rng), u(rng), u(rng)};
    const int f = face(rng);
    p[f / 2] = (f % 2) ? 0.5 : -0.5;
    x[i] = p[0] + g(rng);
    y[i] = p[1] + g(rng);
    z[i] = p[2] + g(rng);
  }
  return simfilter::make_cloud(x, y, z);
}

// Process CPU time, all threads (PoCL's worker threads included).
double cpu_seconds() {
  return static_cast<double>(std::clock()) / CLOCKS_PER_SEC;
}

simfilter::DenoiseReport run(const simfilter::PointCloud& in, simfilter::Backend backend,
                             const std::shared_ptr<simfilter::ComputeContext>& context,
                             double* wall, double* cpu) {
  simfilter::PointCloud c = in;
  simfilter::DenoiseParams p;
  p.backend = backend;
  p.context = context;
  const auto t0 = Clock::now();
  const double c0 = cpu_seconds();
  simfilter::DenoiseReport r = simfilter::denoise(c, p);
  *cpu = cpu_seconds() - c0;
  *wall = std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

void print_report(const char* label, const simfilter::DenoiseReport& r, double wall, double cpu) {
  std::printf("  %-10s total %.3f s wall, %.3f s cpu (%s%s%s)\n", label, wall, cpu,
              r.backend.c_str(), r.device.empty() ? "" : ", ", r.device.c_str());
  for (const auto& s : r.stages)
    std::printf("    %-12s wall %8.3f s   device %8.3f s\n", s.name.c_str(), s.seconds,
                s.device_seconds);
}

double stage_sum(const simfilter::DenoiseReport& r, bool kernel_stages_only) {
  double t = 0;
  for (const auto& s : r.stages)
    if (!kernel_stages_only || s.name == "mcm" || s.name == "normals" || s.name == "frames" ||
        s.name == "descriptors" || s.name == "similarity")
      t += s.seconds;
  return t;
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[(v.size() - 1) / 2];
}

// Index of the run whose wall time is the median.
std::size_t median_index(const std::vector<double>& wall) {
  const double m = median_of(wall);
  for (std::size_t i = 0; i < wall.size(); ++i)
    if (wall[i] == m) return i;
  return 0;
}

void bench(const std::string& name, const simfilter::PointCloud& cloud, int repeat) {
  std::printf("%s: %zu points, %d interleaved runs per backend\n", name.c_str(), cloud.size(),
              repeat);
  // The first OpenCL run opens the device and compiles the kernels (PoCL also keeps a binary
  // cache on disk); the timed runs reuse that context, as a caller keeping it would.
  const auto context = simfilter::make_compute_context();
  double w_cold = 0, c_cold = 0;
  const auto rc = run(cloud, simfilter::Backend::OpenCL, context, &w_cold, &c_cold);
  std::vector<double> w_ref, c_ref, w_ocl, c_ocl, k_ref, k_ocl;
  std::vector<simfilter::DenoiseReport> r_ref, r_ocl;
  for (int i = 0; i < repeat; ++i) {
    double w = 0, c = 0;
    r_ref.push_back(run(cloud, simfilter::Backend::Reference, nullptr, &w, &c));
    w_ref.push_back(w), c_ref.push_back(c), k_ref.push_back(stage_sum(r_ref.back(), true));
    r_ocl.push_back(run(cloud, simfilter::Backend::OpenCL, context, &w, &c));
    w_ocl.push_back(w), c_ocl.push_back(c), k_ocl.push_back(stage_sum(r_ocl.back(), true));
  }
  std::printf("  wall s, reference:");
  for (double v : w_ref) std::printf(" %.3f", v);
  std::printf("; opencl:");
  for (double v : w_ocl) std::printf(" %.3f", v);
  std::printf("; opencl first run (compiles) %.3f\n", w_cold);
  const std::size_t mr = median_index(w_ref), mo = median_index(w_ocl);
  print_report("reference", r_ref[mr], w_ref[mr], c_ref[mr]);
  print_report("opencl", r_ocl[mo], w_ocl[mo], c_ocl[mo]);
  (void)rc;
  std::printf(
      "  speed ratio reference / opencl, medians: wall %.2f, kernel stages %.2f, cpu time %.2f\n\n",
      median_of(w_ref) / median_of(w_ocl), median_of(k_ref) / median_of(k_ocl),
      median_of(c_ref) / median_of(c_ocl));
}

}  // namespace

int main(int argc, char** argv) {
  try {
    int repeat = 3;
    std::vector<std::string> files;
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--repeat" && i + 1 < argc)
        repeat = std::max(1, std::atoi(argv[++i]));
      else
        files.push_back(a);
    }
    if (files.empty()) bench("noisy cube (seed 1)", noisy_cube(100000, 1), repeat);
    for (const auto& f : files) bench(f, simfilter::read_cloud(f), repeat);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_opencl: %s\n", e.what());
    return 1;
  }
  return 0;
}
