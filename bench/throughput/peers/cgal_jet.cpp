// cgal_jet.cpp: throughput peer: CGAL's jet_smooth_point_set (k neighbours, parallel) on a cloud.
// Reads and writes through simfilter's own I/O, so only the smoothing differs from simfilter's
// run; prints one JSON line with the read, smooth and write wall seconds.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/jet_smooth_point_set.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <simfilter/io.hpp>
#include <string>
#include <vector>

#ifndef CGAL_LINKED_WITH_TBB
#error "the throughput peer must run CGAL::Parallel_tag: configure with TBB (libtbb-dev)"
#endif

namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: cgal_jet IN [-o OUT] [-k K]\n");
    return 2;
  }
  std::string in = argv[1], out;
  unsigned k = 30;  // the paper's and simfilter's default neighbourhood size
  for (int a = 2; a + 1 < argc; a += 2) {
    const std::string opt = argv[a];
    if (opt == "-o")
      out = argv[a + 1];
    else if (opt == "-k")
      k = static_cast<unsigned>(std::atoi(argv[a + 1]));
  }
  try {
    auto t0 = Clock::now();
    simfilter::PointCloud cloud = simfilter::read_cloud(in);
    std::vector<Point> pts;
    pts.reserve(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i)  // relative coordinates, like simfilter
      pts.emplace_back(cloud.x[i], cloud.y[i], cloud.z[i]);
    const double t_read = since(t0);
    t0 = Clock::now();
    CGAL::jet_smooth_point_set<CGAL::Parallel_tag>(pts, k);
    const double t_smooth = since(t0);
    double t_write = 0.0;
    if (!out.empty()) {
      t0 = Clock::now();
      for (std::size_t i = 0; i < cloud.size(); ++i) {
        cloud.x[i] = static_cast<float>(pts[i].x());
        cloud.y[i] = static_cast<float>(pts[i].y());
        cloud.z[i] = static_cast<float>(pts[i].z());
      }
      simfilter::write_cloud(out, cloud);
      t_write = since(t0);
    }
    std::printf(
        "{\"peer\":\"cgal_jet_smooth_point_set\",\"k\":%u,\"points\":%zu,"
        "\"read_seconds\":%.6f,\"smooth_seconds\":%.6f,\"write_seconds\":%.6f}\n",
        k, pts.size(), t_read, t_smooth, t_write);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cgal_jet: %s\n", e.what());
    return 3;
  }
  return 0;
}
