// test_io_malformed.cpp: a generated corpus of malformed files; each must fail with its own
// error naming the file, the line or byte, and the problem, exit code 3, and leave no output.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <simfilter/error.hpp>
#include <simfilter/io.hpp>

#include "io/io_util.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;
using namespace simfilter;

namespace {

struct Case {
  const char* id;
  const char* file;  ///< file name (its extension picks the reader)
  std::string content;
  std::vector<std::string> expect;  ///< substrings of the error message
};

std::string ply_hdr(const std::string& fmt, const std::string& body) {
  return "ply\nformat " + fmt + " 1.0\n" + body;
}

std::string bin_floats(int n) {
  return std::string(static_cast<std::size_t>(n) * 4, '\0');
}

std::string las_header(int fmt, std::uint32_t count, std::uint16_t rec, std::size_t total) {
  std::string h(227, '\0');
  std::memcpy(&h[0], "LASF", 4);
  h[24] = 1;
  h[25] = 2;
  auto* p = reinterpret_cast<std::uint8_t*>(&h[0]);
  io::store_le<std::uint16_t>(p + 94, 227);
  io::store_le<std::uint32_t>(p + 96, 227);
  p[104] = static_cast<std::uint8_t>(fmt);
  io::store_le<std::uint16_t>(p + 105, rec);
  io::store_le<std::uint32_t>(p + 107, count);
  for (int a = 0; a < 3; ++a) io::store_le<double>(p + 131 + 8 * a, 0.01);
  if (total > h.size()) h.resize(total, '\0');
  return h;
}

std::string pcd_hdr(const std::string& fields, const std::string& sizes, const std::string& types,
                    const std::string& width, const std::string& points, const std::string& data) {
  return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " +
         sizes + "\nTYPE " + types + "\nCOUNT 1 1 1\nWIDTH " + width +
         "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + points + "\nDATA " + data + "\n";
}

std::vector<Case> corpus() {
  const std::string xyz3 =
      "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n";
  std::vector<Case> v = {
      {"ply_bad_magic",
       "a.ply",
       "plx\nformat ascii 1.0\nend_header\n",
       {"byte 0", "not a PLY file"}},
      {"ply_no_end_header", "a.ply", ply_hdr("ascii", xyz3), {"missing end_header"}},
      {"ply_unknown_type",
       "a.ply",
       ply_hdr("ascii", "element vertex 1\nproperty flot x\nend_header\n1\n"),
       {"line 4", "unknown type 'flot'"}},
      {"ply_unknown_encoding",
       "a.ply",
       ply_hdr("binary_middle_endian", xyz3 + "end_header\n"),
       {"line 2", "unknown PLY encoding 'binary_middle_endian'"}},
      {"ply_property_twice",
       "a.ply",
       ply_hdr("ascii",
               "element vertex 1\nproperty float x\nproperty float y\nproperty float "
               "x\nend_header\n1 2 3\n"),
       {"line 6", "property 'x' named twice in element 'vertex'"}},
      {"ply_property_before_element",
       "a.ply",
       ply_hdr("ascii", "property float x\nend_header\n"),
       {"line 3", "property before any element"}},
      {"ply_no_z",
       "a.ply",
       ply_hdr("ascii", "element vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n"),
       {"element 'vertex' has no property 'z'"}},
      {"ply_count_larger_than_file",
       "a.ply",
       ply_hdr("binary_little_endian",
               "element vertex 1000000000\nproperty float x\nproperty float y\nproperty float "
               "z\nend_header\n") +
           bin_floats(9),
       {"byte 124", "need at least 12000000000 bytes", "only 36 follow"}},
      {"ply_truncated_list",
       "a.ply",
       ply_hdr("binary_little_endian",
               xyz3 + "element face 1\nproperty list uchar int vertex_indices\nend_header\n") +
           bin_floats(3) + std::string("\xc8", 1) + bin_floats(3),
       {"file ends inside a list of element 'face'", "byte 182"}},
      {"ply_ascii_non_numeric",
       "a.ply",
       ply_hdr("ascii", xyz3 + "end_header\n1.0 abc 3.0\n"),
       {"line 8", "expected a float for property 'y' of vertex 0, found 'abc'"}},
      {"ply_ascii_truncated",
       "a.ply",
       ply_hdr(
           "ascii",
           "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n") +
           "0.000000 0.000000 0.000000\n1.000000 1.000000 1.000000\n",
       {"line 10", "file ends inside element 'vertex' (vertex 2 of 3)"}},
      {"ply_negative_list",
       "a.ply",
       ply_hdr("ascii", xyz3 + "element face 1\nproperty list char int "
                               "vertex_indices\nend_header\n0 0 0\n-1 5 5 5\n"),
       {"line 11", "negative list length in element 'face'"}},
      {"ply_bad_count",
       "a.ply",
       ply_hdr("ascii", "element vertex -5\nend_header\n"),
       {"line 3", "element count '-5' is not a non-negative integer"}},

      {"xyz_non_numeric",
       "a.xyz",
       "1 2 3\n4 five 6\n",
       {"line 2, column 2", "'five' is not a number"}},
      {"xyz_column_count",
       "a.xyz",
       "1 2 3\n4 5 6\n7 8\n",
       {"line 3", "expected 3 columns, found 2"}},
      {"xyz_too_few_columns",
       "a.txt",
       "1 2\n3 4\n",
       {"line 1", "expected at least 3 numeric columns"}},
      {"xyz_empty", "a.xyz", "", {"empty file"}},

      {"off_bad_keyword", "a.off", "OFX\n1 0 0\n0 0 0\n", {"line 1", "not an OFF file"}},
      {"off_counts_too_big",
       "a.off",
       "OFF\n1000000 0 0\n0 0 0\n",
       {"line 2", "do not fit", "truncated"}},
      {"off_face_index_range",
       "a.off",
       "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n",
       {"line 6", "face 0 has vertex index 9 out of range (3 vertices)"}},
      {"off_truncated_vertices",
       "a.off",
       "OFF\n3 0 0\n0.000000 0.000000 0.000000\n1.000000 0.000000 0.000000\n",
       {"file ends after 2 of 3 vertices"}},
      {"off_non_numeric",
       "a.off",
       "OFF\n2 0 0\n0 0 0\n1 x 0\n",
       {"line 4", "'x' is not a number (vertex 1)"}},

      {"pcd_no_data",
       "a.pcd",
       "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\n",
       {"missing DATA line"}},
      {"pcd_size_mismatch",
       "a.pcd",
       pcd_hdr("x y z", "4 4", "F F F", "1", "1", "ascii") + "1 2 3\n",
       {"SIZE has 2 entries for 3 fields"}},
      {"pcd_unknown_type",
       "a.pcd",
       pcd_hdr("x y z", "4 4 4", "F F X", "1", "1", "ascii") + "1 2 3\n",
       {"unknown field type X of size 4 for field 'z'"}},
      {"pcd_points_vs_width",
       "a.pcd",
       pcd_hdr("x y z", "4 4 4", "F F F", "2", "3", "ascii") + "1 2 3\n",
       {"POINTS 3 differs from WIDTH x HEIGHT"}},
      {"pcd_no_x",
       "a.pcd",
       pcd_hdr("a y z", "4 4 4", "F F F", "1", "1", "ascii") + "1 2 3\n",
       {"no field 'x'"}},
      {"pcd_binary_too_many",
       "a.pcd",
       pcd_hdr("x y z", "4 4 4", "F F F", "1000", "1000", "binary") + bin_floats(6),
       {"byte 170", "1000 points of 12 bytes need 12000 bytes, only 24 follow"}},
      {"pcd_ascii_non_numeric",
       "a.pcd",
       pcd_hdr("x y z", "4 4 4", "F F F", "2", "2", "ascii") + "1 2 3\n4 abc 6\n",
       {"line 13", "value 2 'abc' is not a valid float32"}},
      {"pcd_compressed_size",
       "a.pcd",
       pcd_hdr("x y z", "4 4 4", "F F F", "1", "1", "binary_compressed") +
           std::string("\x64\0\0\0\x0c\0\0\0", 8) + "ab",
       {"byte 175", "compressed size 100 exceeds the 2 bytes present"}},
      {"pcd_compressed_corrupt",
       "a.pcd",
       pcd_hdr("x y z", "4 4 4", "F F F", "1", "1", "binary_compressed") +
           std::string("\x03\0\0\0\x0c\0\0\0\x20\x05\x00", 11),
       {"byte 183", "corrupt LZF data", "back reference before the start"}},
      {"pcd_unknown_keyword",
       "a.pcd",
       "# .PCD v0.7\nVERSION 0.7\nFIELDZ x y z\n",
       {"line 3", "unknown header keyword 'FIELDZ'"}},

      {"las_bad_signature",
       "a.las",
       std::string("LASX") + std::string(300, '\0'),
       {"byte 0", "not a LAS file"}},
      {"las_short_header",
       "a.las",
       std::string("LASF") + std::string(96, '\0'),
       {"byte 100", "file ends inside the LAS header"}},
      {"las_count_larger_than_file",
       "a.las",
       las_header(0, 1000, 20, 227 + 40),
       {"byte 227", "the header says 1000 points of 20 bytes", "only 40 bytes follow"}},
      {"las_unknown_format",
       "a.las",
       las_header(11, 0, 20, 227),
       {"byte 104", "unknown point data format 11"}},
      {"las_compressed_bit",
       "a.las",
       las_header(0x83, 0, 34, 227),
       {"byte 104", "compressed LAS (LAZ) is not supported yet", "laszip"}},
      {"las_record_too_short",
       "a.las",
       las_header(3, 0, 20, 227),
       {"byte 105", "shorter than the 34 bytes of point format 3"}},
      {"laz_file",
       "a.laz",
       "anything",
       {"compressed LAS (LAZ) is not supported yet", "pdal translate"}},
      {"obj_two_values", "a.obj", "# c\nv 0 0\n", {"line 2", "vertex 0 has 2 values"}},
      {"obj_not_a_number", "a.obj", "v 0 0 0\nv 1 x 1\n", {"line 2", "'x' is not a number"}},
      {"obj_uneven_vertices",
       "a.obj",
       "v 0 0 0 1 0 0\nv 1 1 1\n",
       {"line 2", "vertex 1 has 3 values, expected 6 as the first vertex"}},
      {"obj_face_out_of_range",
       "a.obj",
       "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
       {"line 4", "face vertex index 4 out of range (3 vertices in the file)"}},
      {"obj_face_counts_back_too_far",
       "a.obj",
       "v 0 0 0\nf -1 -2 -1\nv 1 0 0\n",
       {"line 2", "face vertex index -2 out of range (1 vertices before it)"}},
      {"obj_face_index_zero",
       "a.obj",
       "v 0 0 0\nf 0 1 1\n",
       {"line 2", "'0' is not a vertex index"}},
      {"obj_normal_short",
       "a.obj",
       "vn 0 1\nv 0 0 0\n",
       {"line 1", "vertex normal 0 has 2 values"}},
      {"obj_empty", "a.obj", "", {"empty file"}},
      {"obj_blank", "a.obj", "\n  \n", {"no vertices"}},
      {"unknown_extension", "a.foo", "1 2 3\n", {"unknown file format", "'.foo'"}},
  };
  return v;
}

class Malformed : public ::testing::TestWithParam<Case> {};

}  // namespace

TEST_P(Malformed, NamesFileLocationAndProblemAndLeavesNoOutput) {
  const Case& c = GetParam();
  const std::string dir = simfilter_test::temp_dir();
  const std::string in = (fs::path(dir) / c.file).string();
  std::ofstream(in, std::ios::binary) << c.content;
  const std::string out = (fs::path(dir) / "out.ply").string();

  // Library: IoError with the file name, the place and the problem.
  try {
    (void)read_cloud(in);
    ADD_FAILURE() << c.id << ": no error";
  } catch (const IoError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(e.file(), in);
    EXPECT_EQ(msg.rfind(in + ": ", 0), 0u) << msg;
    for (const auto& s : c.expect)
      EXPECT_NE(msg.find(s), std::string::npos) << "missing '" << s << "' in: " << msg;
  }

  // Command line: exit code 3, the same message, no output file, nothing else in the folder.
  std::string text;
  const int rc = simfilter_test::run_cli("convert '" + in + "' '" + out + "'", &text);
  EXPECT_EQ(rc, 3) << text;
  EXPECT_NE(text.find(in), std::string::npos) << text;
  for (const auto& s : c.expect)
    EXPECT_NE(text.find(s), std::string::npos) << "missing '" << s << "' in: " << text;
  EXPECT_FALSE(fs::exists(out));
  std::size_t entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) entries += e.path() != in ? 1 : 0;
  EXPECT_EQ(entries, 0u) << "a temporary or output file was left";
}

INSTANTIATE_TEST_SUITE_P(Corpus, Malformed, ::testing::ValuesIn(corpus()),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           return std::string(i.param.id);
                         });
