// test_octree_data.cpp: octree queries against brute force and the automatic radius on real clouds.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <simfilter/cloud.hpp>
#include <simfilter/io.hpp>
#include <simfilter/octree.hpp>
#include <sstream>

#include "support/test_support.hpp"
#include "test_octree_support.hpp"

using namespace octree_check;
using simfilter::Octree;

namespace {

// Minimal LAS 1.x reader (x, y, z of each point record), used until the library reads LAS.
bool load_las(const std::string& path, std::vector<double> a[3]) {
  std::ifstream in(path, std::ios::binary);
  std::vector<char> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (b.size() < 227 || std::memcmp(b.data(), "LASF", 4) != 0) return false;
  auto get = [&](std::size_t at, auto v) {
    std::memcpy(&v, b.data() + at, sizeof v);
    return v;
  };
  const std::uint32_t offset = get(96, std::uint32_t{});
  const std::uint16_t stride = get(105, std::uint16_t{});
  const std::uint32_t count = get(107, std::uint32_t{});
  double scale[3], shift[3];
  for (int k = 0; k < 3; ++k) {
    scale[k] = get(131 + 8 * k, double{});
    shift[k] = get(155 + 8 * k, double{});
  }
  if (b.size() < offset + std::size_t{count} * stride) return false;
  for (std::uint32_t i = 0; i < count; ++i)
    for (int k = 0; k < 3; ++k)
      a[k].push_back(get(offset + std::size_t{i} * stride + 4 * k, std::int32_t{}) * scale[k] +
                     shift[k]);
  return count > 0;
}

// Loads a data file as the pipeline holds it: float32 relative to the box centre.
bool load(const std::string& rel, Points* p) {
  const std::string path = simfilter_test::data_file(rel);
  simfilter::PointCloud c;
  if (rel.size() > 4 && rel.substr(rel.size() - 4) == ".las") {
    std::vector<double> a[3];
    if (!load_las(path, a)) return false;
    c = simfilter::make_cloud(a[0], a[1], a[2]);
  } else {
    c = simfilter::read_cloud(path);
  }
  p->x = c.x;
  p->y = c.y;
  p->z = c.z;
  return c.size() > 0;
}

class OctreeRealData : public ::testing::TestWithParam<std::string> {};

}  // namespace

TEST_P(OctreeRealData, QueriesMatchBruteForceAndRadiusHoldsK) {
  const std::string rel = GetParam();
  if (!simfilter_test::has_data(rel)) {
    if (simfilter_test::in_ci()) FAIL() << "missing data file " << rel;
    GTEST_SKIP() << "data file " << rel << " not found";
  }
  Points p;
  ASSERT_TRUE(load(rel, &p)) << "could not parse " << rel;
  const int k = 30;
  const float r = simfilter::estimate_radius(p.x.data(), p.y.data(), p.z.data(), p.size(), k);
  ASSERT_GT(r, 0.f);
  Octree oct;
  oct.build(p.x.data(), p.y.data(), p.z.data(), p.size(), r, 2);
  SCOPED_TRACE(rel + " r=" + std::to_string(r) + " level " + std::to_string(oct.grid().level));
  expect_consistent(oct, p);
  // Queries at 500 points spread over the file, and one off the cloud.
  Points q = every(p, p.size() / 500);
  q.add(0.f, 0.f, 0.f);
  expect_queries_match(oct, p, q, r, rel);

  // The mean ball count over the whole cloud is within 5% of k.
  std::vector<std::uint32_t> b;
  double total = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    b.clear();
    oct.ball(p.x[i], p.y[i], p.z[i], r, b);
    total += static_cast<double>(b.size());
  }
  const double mean = total / static_cast<double>(p.size());
  EXPECT_NEAR(mean, k, 0.05 * k) << rel << ": mean ball count " << mean << " at r " << r;
  std::printf("[ octree   ] %s: n=%zu r=%.6g level=%d cells=%zu mean ball=%.2f\n", rel.c_str(),
              p.size(), static_cast<double>(r), oct.grid().level, oct.num_cells(), mean);
}

INSTANTIATE_TEST_SUITE_P(Files, OctreeRealData,
                         ::testing::Values("boulch-pcpnet-shapes/cube100k.xyz",
                                           "boulch-pcpnet-shapes/fandisk100k.xyz",
                                           "stanford-bunny-scans/bun000.ply",
                                           "pdal-testdata/autzen_trim.las"),
                         [](const ::testing::TestParamInfo<std::string>& param_info) {
                           std::string s = param_info.param.substr(param_info.param.find('/') + 1);
                           for (char& c : s)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return s;
                         });
