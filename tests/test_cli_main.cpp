// test_cli_main.cpp: the simfilter command line: exit codes, --help/--version, --json,
// format flags, input protection.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <simfilter/io.hpp>
#include <sstream>

#include "support/test_support.hpp"

namespace fs = std::filesystem;
using simfilter_test::run_cli;

namespace {
using simfilter_test::slurp;

std::string q(const std::string& s) {
  return "'" + s + "'";
}

std::string small_ply(const std::string& dir) {
  const std::string p = (fs::path(dir) / "s.ply").string();
  std::ofstream(p)
      << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
         "property float z\nproperty uchar red\nend_header\n0 0 0 1\n1 0 0 2\n0 1 0 3\nnan 0 0 4\n";
  return p;
}
}  // namespace

TEST(Cli, ExitCodesAndHelp) {
  std::string out;
  EXPECT_EQ(run_cli("", &out), 2) << out;
  EXPECT_EQ(run_cli("--no-such-flag info x", &out), 2) << out;
  EXPECT_EQ(run_cli("info", &out), 2) << out;  // missing argument
  EXPECT_EQ(run_cli("--help", &out), 0);
  EXPECT_NE(out.find("Exit codes: 0 success, 2 usage error"), std::string::npos) << out;
  EXPECT_NE(out.find("3 input/output error"), std::string::npos) << out;
  EXPECT_NE(out.find("4 compute or device error"), std::string::npos) << out;
  for (const char* sub : {"info", "convert"}) {
    EXPECT_EQ(run_cli(std::string(sub) + " --help", &out), 0) << sub;
    EXPECT_NE(out.find(sub), std::string::npos) << out;
  }
  EXPECT_EQ(run_cli("convert --help", &out), 0);
  EXPECT_NE(out.find("--in-place"), std::string::npos) << out;
  EXPECT_NE(out.find("--output-format"), std::string::npos) << out;
  EXPECT_EQ(run_cli("--version", &out), 0);
  EXPECT_NE(out.find(SIMFILTER_VERSION), std::string::npos) << out;
  EXPECT_EQ(run_cli("info /nonexistent/file.ply", &out), 3);
  EXPECT_NE(out.find("/nonexistent/file.ply: cannot open"), std::string::npos) << out;
}

TEST(Cli, InfoTextAndJson) {
  const std::string dir = simfilter_test::temp_dir();
  const std::string in = small_ply(dir);
  std::string text;
  ASSERT_EQ(run_cli("info " + q(in), &text), 0) << text;
  EXPECT_NE(text.find("points"), std::string::npos);
  EXPECT_NE(text.find("red: uint8"), std::string::npos) << text;
  EXPECT_NE(text.find("invalid points (NaN/inf)"), std::string::npos) << text;
  ASSERT_EQ(run_cli("--json info " + q(in), &text), 0) << text;
  EXPECT_NE(text.find("\"points\":4"), std::string::npos) << text;
  EXPECT_NE(text.find("\"invalid_points\":1"), std::string::npos) << text;
  EXPECT_NE(text.find("\"bbox_min\":[0,0,0]"), std::string::npos) << text;
  EXPECT_NE(text.find("\"bbox_max\":[1,1,0]"), std::string::npos) << text;
  EXPECT_NE(text.find("{\"name\":\"red\",\"type\":\"uint8\"}"), std::string::npos) << text;
  // No sample gives no spacing (it read NaN): refused, as a negative count is.
  for (const char* n : {"0", "-5"}) {
    EXPECT_EQ(run_cli("info --sample " + std::string(n) + " " + q(in), &text), 2) << text;
    EXPECT_NE(text.find("must be >= 1, not " + std::string(n)), std::string::npos) << text;
  }
  // One point stored twice has no spacing and no scale: they read "undefined" (null in JSON),
  // not NaN or a zero radius, and the readings over balls are not made up.
  const std::string twice = (fs::path(dir) / "twice.xyz").string();
  std::ofstream(twice) << "1 2 3\n1 2 3\n";
  ASSERT_EQ(run_cli("info " + q(twice), &text), 0) << text;
  EXPECT_EQ(text.find("nan"), std::string::npos) << text;
  EXPECT_NE(text.find("radius (k = 30, estimated)"), std::string::npos) << text;
  EXPECT_NE(text.find("undefined (fewer than two distinct points)"), std::string::npos) << text;
  ASSERT_EQ(run_cli("--json info " + q(twice), &text), 0) << text;
  for (const char* key : {"spacing_mean", "spacing_median", "radius_k30", "noise", "thin_walls",
                          "wall_gap", "sparse_balls", "feature_share"})
    EXPECT_NE(text.find("\"" + std::string(key) + "\":null"), std::string::npos) << key << text;
  EXPECT_NE(text.find("\"points\":2"), std::string::npos) << text;
  // Only invalid points: no bounding box either (it read inf / -inf).
  std::ofstream(twice) << "nan 0 0\n";
  ASSERT_EQ(run_cli("info " + q(twice), &text), 0) << text;
  EXPECT_EQ(text.find("-inf"), std::string::npos) << text;
  EXPECT_NE(text.find("undefined (no valid points)"), std::string::npos) << text;
  ASSERT_EQ(run_cli("--json info " + q(twice), &text), 0) << text;
  EXPECT_NE(text.find("\"bbox_min\":null"), std::string::npos) << text;
  // Two distinct points have a spacing: the distance between them.
  std::ofstream(twice) << "1 2 3\n1 2 5\n";
  ASSERT_EQ(run_cli("--json info " + q(twice), &text), 0) << text;
  EXPECT_NE(text.find("\"spacing_mean\":2,"), std::string::npos) << text;
  // Errors under --json also give a JSON object on stdout.
  ASSERT_EQ(run_cli("--json info " + q(dir + "/missing.ply"), &text), 3);
  EXPECT_NE(text.find("\"exit_code\":3"), std::string::npos) << text;
}

TEST(Cli, ConvertFlagsAndInputProtection) {
  const std::string dir = simfilter_test::temp_dir();
  const std::string in = small_ply(dir);
  const std::string before = slurp(in);
  std::string text;
  // Same file refused without --in-place, input untouched.
  EXPECT_EQ(run_cli("convert " + q(in) + " " + q(in), &text), 2);
  EXPECT_NE(text.find("--in-place"), std::string::npos) << text;
  EXPECT_EQ(slurp(in), before);
  // Format chosen by flag when the extension says nothing.
  const std::string dat = (fs::path(dir) / "cloud.dat").string();
  ASSERT_EQ(run_cli("-q convert --output-format xyz " + q(in) + " " + q(dat), &text), 0) << text;
  ASSERT_EQ(run_cli("--json info --format xyz " + q(dat), &text), 0) << text;
  EXPECT_NE(text.find("\"points\":4"), std::string::npos) << text;
  EXPECT_NE(text.find("\"format\":\"xyz\""), std::string::npos) << text;
  EXPECT_EQ(run_cli("convert --output-format nope " + q(in) + " " + q(dat), &text), 2);
  EXPECT_EQ(run_cli("convert " + q(in) + " " + q(dir + "/x.unknown"), &text), 2) << text;
  // Encoding flag, then a JSON summary with what the target dropped.
  const std::string be = (fs::path(dir) / "be.ply").string();
  ASSERT_EQ(run_cli("convert --encoding binary_big_endian " + q(in) + " " + q(be), &text), 0)
      << text;
  EXPECT_NE(slurp(be).find("format binary_big_endian 1.0"), std::string::npos);
  const std::string off = (fs::path(dir) / "o.off").string();
  ASSERT_EQ(run_cli("--json convert " + q(in) + " " + q(off), &text), 0) << text;
  EXPECT_NE(text.find("\"dropped\":[\"per-point attributes (red)"), std::string::npos) << text;
  EXPECT_NE(text.find("not kept by the output format"), std::string::npos) << text;
  // In place is allowed when asked for.
  ASSERT_EQ(run_cli("-q convert --in-place --encoding binary_little_endian " + q(in) + " " + q(in),
                    &text),
            0)
      << text;
  EXPECT_NE(slurp(in), before);
  EXPECT_EQ(simfilter::read_cloud(in).size(), 4u);
}
