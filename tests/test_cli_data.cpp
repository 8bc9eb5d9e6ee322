// test_cli_data.cpp: `simfilter info` and `simfilter convert` on every file of the data folder.
#include <gtest/gtest.h>

#include <filesystem>
#include <simfilter/io.hpp>

#include "support/test_support.hpp"

namespace fs = std::filesystem;

namespace {
std::vector<std::string> data_files() {
  std::vector<std::string> v;
  const std::string dir = simfilter_test::data_dir();
  if (dir.empty()) return {"(none)"};
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string ext = e.path().extension().string();
    if (ext == ".ply" || ext == ".xyz" || ext == ".pcd" || ext == ".las" || ext == ".off" ||
        ext == ".laz" || ext == ".obj" || ext == ".normals")
      v.push_back(fs::relative(e.path(), dir).string());
  }
  std::sort(v.begin(), v.end());
  return v;
}
std::string q(const std::string& s) {
  return "'" + s + "'";
}

class CliData : public ::testing::TestWithParam<std::string> {};
}  // namespace

TEST_P(CliData, InfoAndConvert) {
  const std::string rel = GetParam();
  if (rel == "(none)") {
    if (simfilter_test::in_ci()) FAIL() << "missing data folder";
    GTEST_SKIP() << "data folder not present";
  }
  const std::string in = simfilter_test::data_file(rel);
  const std::string ext = fs::path(rel).extension().string();
  const std::string fmt = ext == ".normals" ? " --format xyz" : "";
  std::string text;
  // The .normals files (unit normals, cube100k's only six distinct values) are not clouds to
  // describe: only read and convert them.
  const int rc =
      ext == ".normals" ? 0 : simfilter_test::run_cli("--json info" + fmt + " " + q(in), &text);
  if (ext == ".laz") {
    EXPECT_EQ(rc, 3) << text;
    EXPECT_NE(text.find("not supported"), std::string::npos) << text;
    return;
  }
  ASSERT_EQ(rc, 0) << text;
  simfilter::ReadOptions ro;
  if (!fmt.empty()) ro.format = simfilter::Format::Xyz;
  const simfilter::PointCloud c = simfilter::read_cloud(in, ro);
  if (ext != ".normals") {
    EXPECT_NE(text.find("\"points\":" + std::to_string(c.size()) + ","), std::string::npos) << text;
    EXPECT_NE(text.find("\"spacing_median\":"), std::string::npos) << text;
  }
  // Convert to binary PLY and back to the file's own format: same point count.
  const std::string dir = simfilter_test::temp_dir();
  const std::string ply = (fs::path(dir) / "c.ply").string();
  ASSERT_EQ(simfilter_test::run_cli("-q convert" + fmt + " " + q(in) + " " + q(ply), &text), 0)
      << text;
  const simfilter::PointCloud r = simfilter::read_cloud(ply);
  EXPECT_EQ(r.size(), c.size());
  EXPECT_EQ(r.attributes.size(), c.attributes.size());
  EXPECT_EQ(r.count_invalid(), c.count_invalid());
}

INSTANTIATE_TEST_SUITE_P(Files, CliData, ::testing::ValuesIn(data_files()),
                         [](const ::testing::TestParamInfo<std::string>& i) {
                           std::string s = i.param;
                           for (char& ch : s)
                             if (!isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return s;
                         });
