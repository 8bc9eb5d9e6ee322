// bench_opencl.cpp: the whole filter on the OpenCL backend against the reference backend on the
// same cloud, same machine, same run: per-stage wall and device times and the speed ratio.
//
// Usage: bench_opencl [cloud.xyz|cloud.ply ...] (default: a noisy cube of 100k points).
// Only x y z of ASCII files are read (first three numbers of each vertex line).
#include <chrono>
#include <cmath>
#include <cstdio>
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

void bench(const std::string& name, const simfilter::PointCloud& cloud) {
  std::printf("%s: %zu points\n", name.c_str(), cloud.size());
  double w_ref = 0, w_cold = 0, w_warm = 0, c_ref = 0, c_cold = 0, c_warm = 0;
  const auto rr = run(cloud, simfilter::Backend::Reference, nullptr, &w_ref, &c_ref);
  print_report("reference", rr, w_ref, c_ref);
  // The first OpenCL run opens the device and compiles the kernels (PoCL also keeps a binary
  // cache on disk); the second reuses that context, as a caller keeping it would.
  const auto context = simfilter::make_compute_context();
  const auto rc = run(cloud, simfilter::Backend::OpenCL, context, &w_cold, &c_cold);
  print_report("opencl(1)", rc, w_cold, c_cold);
  const auto rw = run(cloud, simfilter::Backend::OpenCL, context, &w_warm, &c_warm);
  print_report("opencl(2)", rw, w_warm, c_warm);
  std::printf(
      "  speed ratio reference / opencl (wall): whole run %.2f (first run %.2f), kernel "
      "stages %.2f; cpu-time ratio %.2f\n\n",
      w_ref / w_warm, w_ref / w_cold, stage_sum(rr, true) / stage_sum(rw, true), c_ref / c_warm);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc < 2) bench("noisy cube (seed 1)", noisy_cube(100000, 1));
    for (int i = 1; i < argc; ++i) bench(argv[i], simfilter::read_cloud(argv[i]));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_opencl: %s\n", e.what());
    return 1;
  }
  return 0;
}
