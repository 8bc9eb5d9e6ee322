// test_io_data.cpp: the real clouds of the data folder keep their values through read, write
// and read (PLY with obj_info and range_grid, double PLY with labels, LAS byte for byte, PCD
// compressed/organized/NaN, six-column XYZ), and every listed file reads.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <simfilter/error.hpp>
#include <simfilter/io.hpp>
#include <sstream>

#include "io/formats.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;
using namespace simfilter;

#define NEED_DATA(rel)                                                    \
  do {                                                                    \
    if (!simfilter_test::has_data(rel)) {                                 \
      if (simfilter_test::in_ci()) FAIL() << "missing data file " << rel; \
      GTEST_SKIP() << "data file " << rel << " not present";              \
    }                                                                     \
  } while (0)

namespace {

using simfilter_test::slurp;
using simfilter_test::tmp;

/// Positions bit for bit (NaN equal to NaN) and every attribute byte for byte.
void expect_same_values(const PointCloud& a, const PointCloud& b, bool same_types = true) {
  ASSERT_EQ(a.size(), b.size());
  std::size_t bad = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int ax = 0; ax < 3; ++ax) {
      const double u = io::output_coord(a, i, ax), v = io::output_coord(b, i, ax);
      if (std::isnan(u) && std::isnan(v)) continue;
      if (std::memcmp(&u, &v, 8) != 0 && bad++ < 5)
        ADD_FAILURE() << "point " << i << " axis " << ax << ": " << u << " vs " << v;
    }
  EXPECT_EQ(bad, 0u);
  ASSERT_EQ(a.attributes.size(), b.attributes.size());
  for (std::size_t k = 0; k < a.attributes.size(); ++k) {
    const Attribute& x = a.attributes[k];
    const Attribute* y = b.find(x.name);
    ASSERT_NE(y, nullptr) << x.name;
    if (same_types) {
      EXPECT_EQ(x.type, y->type) << x.name;
      EXPECT_EQ(x.bytes, y->bytes) << x.name;
    } else {
      for (std::size_t i = 0; i < x.count(); ++i)
        if (!(std::isnan(x.get(i)) && std::isnan(y->get(i)))) {
          ASSERT_EQ(x.get(i), y->get(i)) << x.name << " " << i;
        }
    }
  }
}

}  // namespace

TEST(DataPly, BunnyScanKeepsObjInfoAndRangeGrid) {
  const std::string rel = "stanford-bunny-scans/bun000.ply";
  NEED_DATA(rel);
  const PointCloud c = read_cloud(simfilter_test::data_file(rel));
  ASSERT_EQ(c.size(), 40256u);
  const auto* ex = dynamic_cast<const io::PlyExtras*>(c.meta.extras.get());
  ASSERT_NE(ex, nullptr);
  std::size_t info = 0;
  for (const auto& l : ex->header_lines) info += l.rfind("obj_info", 0) == 0 ? 1 : 0;
  EXPECT_EQ(info, 15u);
  ASSERT_EQ(ex->elements.size(), 2u);
  EXPECT_EQ(ex->elements[1].name, "range_grid");
  EXPECT_EQ(ex->elements[1].count, 204800u);
  for (const char* enc : {"binary_little_endian", "binary_big_endian", "ascii"}) {
    SCOPED_TRACE(enc);
    const std::string p = tmp("bun.ply");
    WriteOptions wo;
    wo.encoding = enc;
    EXPECT_TRUE(write_cloud(p, c, wo).dropped.empty());
    const PointCloud r = read_cloud(p);
    expect_same_values(c, r);
    const auto* rx = dynamic_cast<const io::PlyExtras*>(r.meta.extras.get());
    ASSERT_NE(rx, nullptr);
    EXPECT_EQ(rx->header_lines, ex->header_lines);
    ASSERT_EQ(rx->elements.size(), 2u);
    EXPECT_EQ(rx->elements[1].data, ex->elements[1].data) << "range_grid lists must be identical";
  }
}

TEST(DataPly, DoubleCoordinatesAndLabelsExact) {
  const std::string rel = "cgal-data/b9_training.ply";
  NEED_DATA(rel);
  const PointCloud c = read_cloud(simfilter_test::data_file(rel));
  ASSERT_EQ(c.size(), 22300u);
  ASSERT_NE(c.find("label"), nullptr);
  EXPECT_EQ(c.find("label")->type, ScalarType::Int32);
  EXPECT_GT(c.origin[0], 596000.0);  // georeferenced: float positions are relative
  const std::string p = tmp("b9.ply");
  write_cloud(p, c);
  EXPECT_EQ(slurp(p), slurp(simfilter_test::data_file(rel)))
      << "an unmodified binary PLY writes back identically";
  for (const char* name : {"b9a.ply", "b9.xyz", "b9.pcd"}) {
    SCOPED_TRACE(name);
    WriteOptions wo;
    if (std::string(name) == "b9a.ply") wo.encoding = "ascii";
    const std::string q = tmp(name);
    write_cloud(q, c, wo);
    expect_same_values(c, read_cloud(q), std::string(name) != "b9.xyz");
  }
}

TEST(DataLas, PointRecordsByteIdenticalAndIntegersExact) {
  for (const std::string rel :
       {"pdal-testdata/autzen_trim.las", "pdal-testdata/decompressed/lone-star.las",
        "pdal-testdata/decompressed/las_with_several_extra_byte_bloc.las"}) {
    SCOPED_TRACE(rel);
    NEED_DATA(rel);
    const std::string in = simfilter_test::data_file(rel);
    const PointCloud c = read_cloud(in);
    const auto* ex = dynamic_cast<const io::LasExtras*>(c.meta.extras.get());
    ASSERT_NE(ex, nullptr);
    const std::string raw = slurp(in);
    const auto* b = reinterpret_cast<const std::uint8_t*>(raw.data());
    const std::uint32_t off = io::load_le<std::uint32_t>(b + 96);
    // Coordinates are the file's integers times scale plus offset, exactly.
    for (std::size_t i = 0; i < c.size(); i += 97)
      for (int a = 0; a < 3; ++a) {
        const std::int32_t q = io::load_le<std::int32_t>(b + off + i * ex->record_length + 4 * a);
        ASSERT_EQ(io::output_coord(c, i, a), q * ex->scale[a] + ex->offset[a]) << i;
      }
    const std::string p = tmp("out.las");
    write_cloud(p, c);
    const std::string out = slurp(p);
    ASSERT_EQ(out.size(), raw.size());
    EXPECT_TRUE(out.compare(off, std::string::npos, raw, off, std::string::npos) == 0)
        << "point records differ";
    EXPECT_EQ(out, raw) << "an unmodified cloud writes back the whole file identically";
  }
}

TEST(DataLas, ExtraBytesNamedFromTheVlr) {
  const std::string rel = "pdal-testdata/decompressed/las_with_several_extra_byte_bloc.las";
  NEED_DATA(rel);
  const PointCloud c = read_cloud(simfilter_test::data_file(rel));
  EXPECT_EQ(c.size(), 697721u);
  ASSERT_NE(c.find("Deviation"), nullptr);
  EXPECT_EQ(c.find("Deviation")->type, ScalarType::UInt16);
  ASSERT_NE(c.find("confidence"), nullptr);
  ASSERT_NE(c.find("nir"), nullptr);
}

TEST(DataPcd, CompressedOrganizedWithNaNKeptInEveryEncoding) {
  const std::map<std::string, std::size_t> invalid = {
      {"pcl-data/table_scene_mug_stereo_textured.pcd", 97920},
      {"pcl-data/milk_cartoon_all_small_clorox.pcd", 65793},
      {"pcl-data/room_scan1.pcd", 0}};
  for (const auto& [rel, nan] : invalid) {
    SCOPED_TRACE(rel);
    NEED_DATA(rel);
    const PointCloud c = read_cloud(simfilter_test::data_file(rel));
    EXPECT_EQ(c.meta.encoding, "binary_compressed");
    EXPECT_EQ(c.count_invalid(), nan);
    const auto* ex = dynamic_cast<const io::PcdExtras*>(c.meta.extras.get());
    ASSERT_NE(ex, nullptr);
    for (const char* enc : {"binary_compressed", "binary", "ascii"}) {
      SCOPED_TRACE(enc);
      const std::string p = tmp("o.pcd");
      WriteOptions wo;
      wo.encoding = enc;
      write_cloud(p, c, wo);
      const PointCloud r = read_cloud(p);
      expect_same_values(c, r);
      const auto* rx = dynamic_cast<const io::PcdExtras*>(r.meta.extras.get());
      ASSERT_NE(rx, nullptr);
      EXPECT_EQ(rx->width, ex->width);
      EXPECT_EQ(rx->height, ex->height);
      EXPECT_EQ(rx->viewpoint, ex->viewpoint);
      if (std::string(enc) == "binary_compressed") {
        EXPECT_LT(fs::file_size(p), c.size() * 16) << "LZF must actually compress";
      }
    }
  }
}

TEST(DataXyz, SixColumnShapesExact) {
  const std::string dir = simfilter_test::data_file("punet-mc5k");
  if (dir.empty() || !fs::is_directory(dir)) {
    if (simfilter_test::in_ci()) FAIL() << "missing punet-mc5k";
    GTEST_SKIP() << "punet-mc5k not present";
  }
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".xyz") continue;
    SCOPED_TRACE(e.path().filename().string());
    const PointCloud c = read_cloud(e.path().string());
    ASSERT_EQ(c.size(), 5000u);
    ASSERT_EQ(c.attributes.size(), 3u);
    EXPECT_EQ(c.attributes[0].name, "nx");
    const std::string p = tmp("s.xyz");
    write_cloud(p, c);
    expect_same_values(c, read_cloud(p));
    const std::string q = tmp("s.ply");
    write_cloud(q, c);
    expect_same_values(c, read_cloud(q));
    ++files;
  }
  EXPECT_EQ(files, 20u);
}

TEST(DataAll, EveryListedFileReadsOrSaysNotSupported) {
  const std::string dir = simfilter_test::data_dir();
  if (dir.empty()) {
    if (simfilter_test::in_ci()) FAIL() << "missing data folder";
    GTEST_SKIP() << "data folder not present";
  }
  // Point counts from SOURCES.md.
  const std::map<std::string, std::size_t> count = {
      {"boulch-pcpnet-shapes/cube100k.xyz", 100000},
      {"boulch-pcpnet-shapes/fandisk100k.xyz", 100000},
      {"boulch-pcpnet-shapes/armadillo100k.xyz", 100000},
      {"boulch-pcpnet-shapes/cube100k.normals", 100000},
      {"cgal-data/fandisk.off", 6475},
      {"cgal-data/anchor_dense.off", 3793},
      {"stanford-bunny-zipper/bun_zipper.ply", 35947},
      {"stanford-bunny-scans/bun000.ply", 40256},
      {"stanford-bunny-scans/bun045.ply", 40097},
      {"pdal-testdata/decompressed/lone-star.las", 518862},
      {"pdal-testdata/decompressed/las_with_several_extra_byte_bloc.las", 697721},
      {"pdal-testdata/autzen_trim.las", 110000},
      {"cgal-data/b9_training.ply", 22300},
      {"pcl-data/table_scene_mug_stereo_textured.pcd", 307200},
      {"pcl-data/milk_cartoon_all_small_clorox.pcd", 307200},
      {"pcl-data/room_scan1.pcd", 112586},
      {"punet-mc5k/casting.xyz", 5000},
      {"stanford-dragon/dragon_small.obj", 22998}};
  std::size_t checked = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), dir).string();
    const std::string ext = e.path().extension().string();
    SCOPED_TRACE(rel);
    if (ext == ".laz") {
      try {
        (void)read_cloud(e.path().string());
        ADD_FAILURE() << "expected a not-supported error";
      } catch (const IoError& err) {
        EXPECT_NE(std::string(err.what()).find("not supported"), std::string::npos) << err.what();
      }
      ++checked;
      continue;
    }
    ReadOptions ro;
    if (ext == ".normals")
      ro.format = Format::Xyz;  // three-column text next to each .xyz
    else if (format_from_extension(rel) == Format::Unknown)
      continue;  // README, bun.conf, SOURCES.md
    const PointCloud c = read_cloud(e.path().string(), ro);
    EXPECT_GT(c.size(), 0u);
    auto it = count.find(rel);
    if (it != count.end()) {
      EXPECT_EQ(c.size(), it->second);
    }
    ++checked;
  }
  EXPECT_GE(checked, 40u);
}
