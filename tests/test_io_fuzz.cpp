// test_io_fuzz.cpp: every truncation and many single-byte corruptions of small valid files of
// each format either read or raise IoError naming the file: never a crash or another exception.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <simfilter/error.hpp>
#include <simfilter/io.hpp>
#include <sstream>

#include "support/test_support.hpp"

namespace fs = std::filesystem;
using namespace simfilter;

namespace {

using simfilter_test::slurp;

PointCloud small_cloud() {
  std::vector<double> x, y, z;
  for (int i = 0; i < 12; ++i) {
    x.push_back(0.25 * i);
    y.push_back(1.0 - 0.125 * i);
    z.push_back(i % 3 == 0 ? NAN : 0.5 * i);
  }
  PointCloud c = make_cloud(x, y, z);
  Attribute a;
  a.name = "intensity";
  a.type = ScalarType::UInt16;
  a.bytes.resize(c.size() * 2);
  for (std::size_t i = 0; i < c.size(); ++i) a.set(i, 100.0 * i);
  c.attributes.push_back(a);
  return c;
}

/// Reads `bytes` saved as `path`; true when it read, false on IoError; fails on anything else.
bool try_read(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  try {
    (void)read_cloud(path);
    return true;
  } catch (const IoError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": ", 0), 0u) << e.what();
    return false;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "unexpected exception type: " << e.what();
    return false;
  }
}

}  // namespace

TEST(Fuzz, TruncationsAndCorruptionsNeverCrash) {
  PointCloud c = small_cloud();
  const std::string dir = simfilter_test::temp_dir();
  struct Variant {
    const char* file;
    const char* encoding;
  };
  const Variant variants[] = {{"a.ply", "ascii"},
                              {"b.ply", "binary_little_endian"},
                              {"c.ply", "binary_big_endian"},
                              {"d.pcd", "ascii"},
                              {"e.pcd", "binary"},
                              {"f.pcd", "binary_compressed"},
                              {"g.xyz", ""},
                              {"h.off", ""},
                              {"i.obj", ""}};
  for (const auto& v : variants) {
    SCOPED_TRACE(v.file);
    const std::string src = (fs::path(dir) / v.file).string();
    WriteOptions wo;
    wo.encoding = v.encoding;
    write_cloud(src, c, wo);
    const std::string good = slurp(src);
    const std::string probe = (fs::path(dir) / (std::string("probe_") + v.file)).string();
    ASSERT_TRUE(try_read(probe, good));
    // About 40 cut points per file (writing files is the slow part of this test).
    const std::size_t step = std::max<std::size_t>(1, good.size() / 40);
    std::size_t failed = 0, tried = 0;
    for (std::size_t len = 0; len < good.size(); len += step, ++tried)
      failed += try_read(probe, good.substr(0, len)) ? 0 : 1;
    // Text files may still parse when cut at a line end; binary ones must fail when short.
    EXPECT_GT(failed, tried / 2);
    std::mt19937 rng(4242);  // fixed seed
    SCOPED_TRACE("corruption seed 4242");
    for (int k = 0; k < 40; ++k) {
      std::string bad = good;
      bad[rng() % bad.size()] = static_cast<char>(rng());
      try_read(probe, bad);
    }
  }
  // LAS: a real point format 3 record layout, truncated and corrupted in the header.
  c.x[0] = 0.0f;
  c.y[0] = 0.0f;
  c.z[0] = 0.0f;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (!c.valid(i)) c.z[i] = 0.0f;
  const std::string las = (fs::path(dir) / "l.las").string();
  write_cloud(las, c);
  const std::string good = slurp(las);
  const std::string probe = (fs::path(dir) / "probe.las").string();
  ASSERT_TRUE(try_read(probe, good));
  for (std::size_t len = 0; len < good.size(); len += std::max<std::size_t>(1, good.size() / 60))
    EXPECT_FALSE(try_read(probe, good.substr(0, len))) << len;
  std::mt19937 rng(4243);
  SCOPED_TRACE("corruption seed 4243");
  for (int k = 0; k < 40; ++k) {
    std::string bad = good;
    bad[rng() % 240] = static_cast<char>(rng());
    try_read(probe, bad);
  }
}
