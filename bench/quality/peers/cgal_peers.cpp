// cgal_peers.cpp: CGAL's jet and bilateral point-set smoothing on an XYZ file, for the quality
// bench.
//
// Usage: cgal_peers jet|bilateral IN.xyz OUT.xyz [--k K] [--angle DEG] [--iters N]
//                   [--orient gt|mst|none]
// IN holds "x y z" or "x y z nx ny nz" per line. With six columns and --orient gt (the default
// when the columns are there) the PCA normals take the sign of the given normal, which is the
// best case for the bilateral filter (no orientation errors); --orient mst uses CGAL's
// minimum-spanning-tree propagation instead. OUT gets "x y z" in input order.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/bilateral_smooth_point_set.h>
#include <CGAL/jet_smooth_point_set.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/pca_estimate_normals.h>
#include <CGAL/property_map.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;
// Point, normal, input index (mst_orient_normals reorders the range).
using PointNormal = std::tuple<Point, Vector, std::size_t>;

namespace {

bool read_xyz(const std::string& path, std::vector<PointNormal>& pts, std::vector<Vector>& given,
              bool& has_normals) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  has_normals = true;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    double v[6];
    int n = 0;
    while (n < 6 && ss >> v[n]) ++n;
    if (n < 3) continue;
    pts.emplace_back(Point(v[0], v[1], v[2]), Vector(0, 0, 0), pts.size());
    if (n == 6)
      given.emplace_back(v[3], v[4], v[5]);
    else
      has_normals = false;
  }
  return !pts.empty();
}

int usage() {
  std::fprintf(stderr,
               "usage: cgal_peers jet|bilateral IN.xyz OUT.xyz [--k K] [--angle DEG] "
               "[--iters N] [--orient gt|mst|none]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) return usage();
  const std::string method = argv[1], in_path = argv[2], out_path = argv[3];
  unsigned k = 30;
  double angle = 30.0;
  int iters = 3;
  std::string orient;
  for (int i = 4; i + 1 < argc; i += 2) {
    const std::string opt = argv[i];
    if (opt == "--k")
      k = static_cast<unsigned>(std::atoi(argv[i + 1]));
    else if (opt == "--angle")
      angle = std::atof(argv[i + 1]);
    else if (opt == "--iters")
      iters = std::atoi(argv[i + 1]);
    else if (opt == "--orient")
      orient = argv[i + 1];
    else
      return usage();
  }
  std::vector<PointNormal> pts;
  std::vector<Vector> given;
  bool has_normals = false;
  if (!read_xyz(in_path, pts, given, has_normals)) {
    std::fprintf(stderr, "cgal_peers: cannot read points from %s\n", in_path.c_str());
    return 3;
  }
  if (orient.empty()) orient = has_normals ? "gt" : "mst";
  const auto t0 = std::chrono::steady_clock::now();
  auto pmap = CGAL::Nth_of_tuple_property_map<0, PointNormal>();
  auto nmap = CGAL::Nth_of_tuple_property_map<1, PointNormal>();
  if (method == "jet") {
    CGAL::jet_smooth_point_set<CGAL::Sequential_tag>(pts, k, CGAL::parameters::point_map(pmap));
  } else if (method == "bilateral") {
    CGAL::pca_estimate_normals<CGAL::Sequential_tag>(
        pts, k, CGAL::parameters::point_map(pmap).normal_map(nmap));
    if (orient == "gt") {
      if (!has_normals) {
        std::fprintf(stderr, "cgal_peers: --orient gt needs six columns in %s\n", in_path.c_str());
        return 2;
      }
      // Only the sign is taken from the given normal; the direction stays the PCA estimate.
      for (std::size_t i = 0; i < pts.size(); ++i)
        if (std::get<1>(pts[i]) * given[i] < 0) std::get<1>(pts[i]) = -std::get<1>(pts[i]);
    } else if (orient == "mst") {
      // mst_orient_normals moves unorientable points to the end; the stored index restores order.
      CGAL::mst_orient_normals(pts, k, CGAL::parameters::point_map(pmap).normal_map(nmap));
      std::vector<PointNormal> ordered(pts.size());
      for (const auto& p : pts) ordered[std::get<2>(p)] = p;
      pts.swap(ordered);
    } else if (orient != "none") {
      return usage();
    }
    for (int it = 0; it < iters; ++it)
      CGAL::bilateral_smooth_point_set<CGAL::Sequential_tag>(
          pts, k, CGAL::parameters::point_map(pmap).normal_map(nmap).sharpness_angle(angle));
  } else {
    return usage();
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string tmp = out_path + ".tmp";
  {
    std::ofstream out(tmp);
    out.precision(9);
    for (const auto& p : pts) {
      const Point& q = std::get<0>(p);
      out << q.x() << ' ' << q.y() << ' ' << q.z() << '\n';
    }
    if (!out) {
      std::fprintf(stderr, "cgal_peers: cannot write %s\n", tmp.c_str());
      return 3;
    }
  }
  if (std::rename(tmp.c_str(), out_path.c_str()) != 0) {
    std::fprintf(stderr, "cgal_peers: cannot rename %s\n", tmp.c_str());
    return 3;
  }
  std::fprintf(stderr, "cgal_peers: %s %zu points in %.2f s\n", method.c_str(), pts.size(), secs);
  return 0;
}
