// bench_io.cpp: read and write throughput of every format on a synthetic cloud (float x y z +
// uchar red green blue), points set by SIMFILTER_BENCH_IO_POINTS (default 1,000,000).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <random>
#include <simfilter/io.hpp>

namespace fs = std::filesystem;
using namespace simfilter;

namespace {

std::size_t bench_points() {
  const char* e = std::getenv("SIMFILTER_BENCH_IO_POINTS");
  return e ? static_cast<std::size_t>(std::atoll(e)) : 1000000;
}

const PointCloud& cloud() {
  static const PointCloud c = [] {
    const std::size_t n = bench_points();
    std::mt19937 rng(99);  // fixed seed
    std::uniform_real_distribution<float> u(0.f, 10.f);
    std::vector<double> x(n), y(n), z(n);
    for (std::size_t i = 0; i < n; ++i) {
      x[i] = u(rng);
      y[i] = u(rng);
      z[i] = u(rng);
    }
    PointCloud p = make_cloud(x, y, z);
    for (const char* name : {"red", "green", "blue"}) {
      Attribute a;
      a.name = name;
      a.type = ScalarType::UInt8;
      a.bytes.resize(n);
      for (auto& b : a.bytes) b = static_cast<std::uint8_t>(rng());
      p.attributes.push_back(a);
    }
    return p;
  }();
  return c;
}

std::string path(const std::string& name) {
  return (fs::temp_directory_path() / ("simfilter_bench_io_" + name)).string();
}

void BM_Write(benchmark::State& st, std::string file, std::string enc) {
  const PointCloud& c = cloud();
  WriteOptions wo;
  wo.encoding = enc;
  for (auto _ : st) write_cloud(path(file), c, wo);
  st.counters["Mpoints/s"] = benchmark::Counter(
      static_cast<double>(c.size()) * st.iterations() / 1e6, benchmark::Counter::kIsRate);
  st.counters["MB"] = static_cast<double>(fs::file_size(path(file))) / 1e6;
}

void BM_Read(benchmark::State& st, std::string file, std::string enc) {
  const PointCloud& c = cloud();
  WriteOptions wo;
  wo.encoding = enc;
  write_cloud(path(file), c, wo);
  for (auto _ : st) benchmark::DoNotOptimize(read_cloud(path(file)).size());
  st.counters["Mpoints/s"] = benchmark::Counter(
      static_cast<double>(c.size()) * st.iterations() / 1e6, benchmark::Counter::kIsRate);
  fs::remove(path(file));
}

}  // namespace

BENCHMARK_CAPTURE(BM_Write, ply_binary, "w.ply", "binary_little_endian")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, ply_binary, "r.ply", "binary_little_endian")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Write, ply_ascii, "wa.ply", "ascii")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, ply_ascii, "ra.ply", "ascii")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Write, xyz, "w.xyz", "")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, xyz, "r.xyz", "")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Write, pcd_binary, "w.pcd", "binary")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, pcd_binary, "r.pcd", "binary")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Write, pcd_compressed, "wc.pcd", "binary_compressed")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, pcd_compressed, "rc.pcd", "binary_compressed")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Write, las, "w.las", "")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, las, "r.las", "")->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
