// throughput_io.cpp: wall seconds of simfilter's reader and writer on one file (median of runs).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <simfilter/io.hpp>
#include <string>
#include <vector>

namespace {
using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: throughput_io IN [RUNS] [OUT]\n");
    return 2;
  }
  const std::string in = argv[1];
  const int runs = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  const std::string out = argc > 3 ? argv[3] : "";
  try {
    std::vector<double> rd, wr;
    std::size_t n = 0;
    for (int r = 0; r < runs; ++r) {
      auto t0 = Clock::now();
      simfilter::PointCloud cloud = simfilter::read_cloud(in);
      rd.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
      n = cloud.size();
      if (!out.empty()) {
        t0 = Clock::now();
        simfilter::write_cloud(out, cloud);
        wr.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
      }
    }
    std::printf("{\"file\":\"%s\",\"points\":%zu,\"runs\":%d,\"read_seconds\":%.6f", in.c_str(), n,
                runs, median(rd));
    if (!wr.empty()) std::printf(",\"write_seconds\":%.6f", median(wr));
    std::printf("}\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "throughput_io: %s\n", e.what());
    return 3;
  }
  return 0;
}
