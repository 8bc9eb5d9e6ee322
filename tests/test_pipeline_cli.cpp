// test_pipeline_cli.cpp: the denoise, smooth, bilateral and similarity subcommands end to end.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <simfilter/denoise.hpp>
#include <simfilter/io.hpp>

#include "support/test_support.hpp"

namespace {

using namespace simfilter;
namespace fs = std::filesystem;

// A noisy cube with a colour and a label column, written as binary PLY.
std::string write_input(const std::string& dir, std::uint64_t seed) {
  std::vector<double> x, y, z;
  simfilter_test::noisy_cube(3000, 0.01, seed, x, y, z);
  PointCloud c = make_cloud(x, y, z);
  Attribute label{"label", ScalarType::Int32, {}};
  label.bytes.resize(c.size() * 4);
  for (std::size_t i = 0; i < c.size(); ++i) label.set(i, static_cast<double>(i));
  c.attributes.push_back(label);
  const std::string path = dir + "/in.ply";
  write_cloud(path, c);
  return path;
}

// Stage names that the denoise run reports to the progress callback, in order.
const char* const kStages[] = {"radius", "mcm",         "octree",    "normals",
                               "frames", "descriptors", "similarity"};

TEST(PipelineCli, ProgressIsOneLinePerStageOnAPipeAndOffWithQuiet) {
  const std::string dir = simfilter_test::temp_dir();
  const std::string in = write_input(dir, 13);
  const std::string args = "denoise '" + in + "' -o '" + dir + "/out.ply' --backend reference";
  std::string log;
  ASSERT_EQ(simfilter_test::run_cli(args, &log), 0) << log;  // stderr is a pipe here
  std::size_t at = 0;
  for (const char* stage : kStages) {  // each stage's line, in run order
    const std::size_t hit = log.find(std::string(stage) + ": done in ", at);
    ASSERT_NE(hit, std::string::npos) << stage << "\n" << log;
    at = hit;
  }
  EXPECT_EQ(log.find('\r'), std::string::npos) << "no bar redraws off a terminal";
  ASSERT_EQ(simfilter_test::run_cli("-q " + args, &log), 0) << log;
  EXPECT_EQ(log.find("done in"), std::string::npos) << log;
}

TEST(PipelineCli, ProgressBarOnATerminalShowsStagePercentAndEta) {
  int master = -1, slave = -1;
  if (openpty(&master, &slave, nullptr, nullptr, nullptr) != 0) GTEST_SKIP() << "no pty";
  const std::string tty = ttyname(slave);
  const std::string dir = simfilter_test::temp_dir();
  const std::string in = write_input(dir, 17);
  // stderr (only) on the terminal; the output of the run is read from the pty's master side.
  const std::string cmd = std::string("'") + SIMFILTER_CLI_PATH + "' denoise '" + in + "' -o '" +
                          dir + "/out.ply' --backend reference >/dev/null 2>'" + tty + "'";
  const int status = std::system(cmd.c_str());
  const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  close(slave);
  fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
  std::string bar;
  char buf[4096];
  for (ssize_t got; (got = read(master, buf, sizeof buf)) > 0;) bar.append(buf, buf + got);
  close(master);
  ASSERT_EQ(rc, 0) << bar;
  for (const char* stage : kStages)
    EXPECT_NE(bar.find("\r\033[K" + std::string(stage)), std::string::npos) << stage << bar;
  EXPECT_NE(bar.find("%"), std::string::npos) << bar;
  EXPECT_NE(bar.find(" ETA "), std::string::npos) << bar;
  char last[64];  // the last stage's closing line, as the CLI pads the stage name
  std::snprintf(last, sizeof last, "%-20s done in ", "similarity");
  EXPECT_NE(bar.find(last), std::string::npos) << bar;
}

TEST(PipelineCli, DenoiseWritesTheCloudAndPrintsTheReport) {
  const std::string dir = simfilter_test::temp_dir();
  const std::string in = write_input(dir, 11);
  const std::string out = dir + "/out.ply";
  std::string log;
  ASSERT_EQ(simfilter_test::run_cli(
                "denoise '" + in + "' -o '" + out +
                    "' --backend reference --search 1 --passes 1 --dump smooth,weight_sum",
                &log),
            0)
      << log;
  EXPECT_NE(log.find("radius"), std::string::npos) << log;
  EXPECT_NE(log.find("similarity:"), std::string::npos) << log;  // time of the stage
  const PointCloud a = read_cloud(in), b = read_cloud(out);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_NE(b.find("label"), nullptr);
  ASSERT_NE(b.find("smooth_x"), nullptr);
  ASSERT_NE(b.find("weight_sum"), nullptr);
  EXPECT_EQ(b.find("label")->get(1234), 1234.0);
  double moved = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    moved = std::max(moved, std::fabs(a.absolute(i, 0) - b.absolute(i, 0)));
  EXPECT_GT(moved, 0.0);
  EXPECT_LT(moved, 0.2);

  // The same run through the library gives the same positions.
  PointCloud c = read_cloud(in);
  DenoiseParams p;
  p.backend = Backend::Reference;
  p.search = 1;  // as the command line above
  p.passes = 1;
  denoise(c, p);
  // (The file holds float32 absolute coordinates: equal to float rounding.)
  for (std::size_t i = 0; i < c.size(); ++i)
    ASSERT_NEAR(c.absolute(i, 2), b.absolute(i, 2), 2e-7) << i;
}

TEST(PipelineCli, JsonReportAndOptions) {
  const std::string dir = simfilter_test::temp_dir();
  const std::string in = write_input(dir, 12);
  std::string log;
  ASSERT_EQ(simfilter_test::run_cli("--json -q denoise '" + in + "' -o '" + dir +
                                        "/o.xyz' --backend reference --grid 3 --search 2 "
                                        "--sigma 0.004 --mcm-iterations 4 --interpolation rbf "
                                        "--descriptor-value graph --orientation viewpoint "
                                        "--viewpoint 0,0,0 --passes 2 --radius 0.15",
                                    &log),
            0)
      << log;
  EXPECT_NE(log.find("\"backend\":\"reference\""), std::string::npos) << log;
  EXPECT_NE(log.find("\"sigma\":0.004"), std::string::npos) << log;
  EXPECT_NE(log.find("\"radius\":0.15"), std::string::npos) << log;
  EXPECT_NE(log.find("\"stages\":[{"), std::string::npos) << log;
  // A given radius is sized for no ball; the automatic one says which (the noisy ball's
  // options parse, and a cube whose noise is about 0.04 of the radius keeps the 30-point ball).
  EXPECT_EQ(log.find("\"neighbors\""), std::string::npos) << log;
  log.clear();
  ASSERT_EQ(simfilter_test::run_cli("--json -q denoise '" + in + "' -o '" + dir +
                                        "/o.xyz' --backend reference --neighbors-noisy 45 "
                                        "--noisy-ball-pivot 0.25",
                                    &log),
            0)
      << log;
  EXPECT_EQ(simfilter_test::json_number(log, "neighbors"), 30.0) << log;
  EXPECT_EQ(log.find("\"neighbors_tried\""), std::string::npos) << log;
  EXPECT_NE(log.find("\"name\":\"noisy ball\""), std::string::npos) << log;
  EXPECT_NE(simfilter_test::run_cli(
                "-q denoise '" + in + "' -o '" + dir + "/o.xyz' --neighbors-noisy -1", &log),
            0);
}

TEST(PipelineCli, SimilarityWritesPropertyAndColours) {
  const std::string dir = simfilter_test::temp_dir();
  const std::string in = write_input(dir, 13);
  const std::string out = dir + "/sim.ply";
  std::string log;
  ASSERT_EQ(simfilter_test::run_cli(
                "-q similarity '" + in + "' --point 17 -o '" + out + "' --backend reference", &log),
            0)
      << log;
  const PointCloud b = read_cloud(out);
  const Attribute* s = b.find("similarity");
  ASSERT_NE(s, nullptr);
  ASSERT_NE(b.find("red"), nullptr);
  ASSERT_NE(b.find("blue"), nullptr);
  EXPECT_EQ(b.find("red")->type, ScalarType::UInt8);
  EXPECT_EQ(s->get(17), 1.0);  // identical descriptor
  EXPECT_EQ(b.find("red")->get(17), 255.0);
  EXPECT_EQ(b.find("blue")->get(17), 0.0);
  double lo = 1.0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    ASSERT_GE(s->get(i), 0.0);
    ASSERT_LE(s->get(i), 1.0);
    lo = std::min(lo, s->get(i));
    EXPECT_EQ(b.absolute(i, 0), read_cloud(in).absolute(i, 0)) << i;  // positions untouched
    if (i > 20) break;
  }
  EXPECT_LT(lo, 1.0);
}

TEST(PipelineCli, SmoothAndBilateralRun) {
  const std::string dir = simfilter_test::temp_dir();
  const std::string in = write_input(dir, 14);
  std::string log;
  for (const std::string cmd : {"smooth", "bilateral"}) {
    const std::string out = dir + "/" + cmd + ".ply";
    ASSERT_EQ(
        simfilter_test::run_cli(cmd + " '" + in + "' -o '" + out + "' --backend reference", &log),
        0)
        << log;
    EXPECT_EQ(read_cloud(out).size(), 3000u);
  }
}

TEST(PipelineCli, ErrorsGiveExitCodesAndNoOutput) {
  const std::string dir = simfilter_test::temp_dir();
  const std::string in = write_input(dir, 15);
  const std::string out = dir + "/never.ply";
  std::string log;
  EXPECT_EQ(simfilter_test::run_cli("denoise '" + in + "' -o '" + out + "' --grid 1", &log), 2)
      << log;
  EXPECT_EQ(simfilter_test::run_cli("denoise '" + in + "' -o '" + out + "' --dump colour", &log), 2)
      << log;
  EXPECT_NE(log.find("colour"), std::string::npos) << log;
  EXPECT_EQ(
      simfilter_test::run_cli("denoise '" + in + "' -o '" + out + "' --orientation input", &log), 2)
      << log;
  EXPECT_EQ(simfilter_test::run_cli("denoise '" + dir + "/missing.ply' -o '" + out + "'", &log), 3)
      << log;
  EXPECT_EQ(simfilter_test::run_cli("similarity '" + in + "' --point 3000 -o '" + out + "'", &log),
            2)
      << log;
  // A negative index is refused as such (CLI11 would wrap it into the largest index).
  EXPECT_EQ(simfilter_test::run_cli("similarity '" + in + "' --point -1 -o '" + out + "'", &log), 2)
      << log;
  EXPECT_NE(log.find("not -1"), std::string::npos) << log;
  // A 0|1 switch given anything else is refused, not read as "on".
  for (const char* sw :
       {"--thin-walls 2", "--separate-sides yes", "--reach-isolated -1", "--opencl-tiles 2"}) {
    EXPECT_EQ(simfilter_test::run_cli("denoise '" + in + "' -o '" + out + "' " + sw, &log), 2)
        << sw << ": " << log;
    EXPECT_NE(log.find(std::string(sw).substr(0, std::string(sw).find(' '))), std::string::npos)
        << sw << ": the error names the flag: " << log;
  }
  EXPECT_EQ(
      simfilter_test::run_cli("bilateral '" + in + "' -o '" + out + "' --opencl-tiles 2", &log), 2)
      << log;
  for (const char* cmd : {"denoise", "smooth", "bilateral"}) {
    EXPECT_EQ(simfilter_test::run_cli(
                  std::string(cmd) + " '" + in + "' -o '" + out + "' --threads -3", &log),
              2)
        << cmd << ": " << log;
    EXPECT_NE(log.find("threads must be >= 0"), std::string::npos) << cmd << ": " << log;
  }
  EXPECT_FALSE(fs::exists(out));
}

// A cloud of one point repeated has no automatic radius: the error says what to give, and with
// a radius the filter runs and leaves the points where they are.
TEST(PipelineCli, WarnsWhenTheRadiusLeavesManyPointsUnchanged) {
  // A dense patch (60 x 60 at spacing 0.01) sets the automatic radius; 600 points at spacing 1
  // beside it then hold only themselves in their balls and keep their positions: 600 of 4,200
  // (14.3 %) is over the 10 % that warns. The dense patch alone gives no warning.
  const std::string dir = simfilter_test::temp_dir();
  std::vector<double> x, y, z;
  std::mt19937 rng(20261222);
  std::normal_distribution<double> noise(0.0, 0.001);
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      x.push_back(0.01 * i);
      y.push_back(0.01 * j);
      z.push_back(noise(rng));
    }
  const std::string dense = dir + "/dense.ply", mixed = dir + "/mixed.ply", out = dir + "/o.ply";
  write_cloud(dense, make_cloud(x, y, z));
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 20; ++j) {
      x.push_back(10.0 + i);
      y.push_back(j);
      z.push_back(noise(rng));
    }
  write_cloud(mixed, make_cloud(x, y, z));
  std::string log;
  for (const char* backend : {"reference", "opencl"}) {
    const std::string b = std::string(" --backend ") + backend;
    ASSERT_EQ(simfilter_test::run_cli("-q denoise '" + dense + "' -o '" + out + "'" + b, &log), 0)
        << log;
    EXPECT_EQ(log.find("warning"), std::string::npos) << log;
    ASSERT_EQ(simfilter_test::run_cli("-q denoise '" + mixed + "' -o '" + out + "'" + b, &log), 0)
        << log;
    EXPECT_NE(log.find("warning: 14.3 % of the valid points (600 of 4200) have fewer than 4"),
              std::string::npos)
        << log;
    EXPECT_NE(log.find("A larger --radius"), std::string::npos) << log;
    // The same for the filters without the isolated points' step.
    ASSERT_EQ(simfilter_test::run_cli("-q bilateral '" + mixed + "' -o '" + out + "'" + b, &log), 0)
        << log;
    EXPECT_NE(log.find("(600 of 4200)"), std::string::npos) << log;
    // A radius that reaches the sparse points leaves none of them alone: no warning.
    ASSERT_EQ(simfilter_test::run_cli(
                  "-q bilateral '" + mixed + "' -o '" + out + "' --radius 2.5" + b, &log),
              0)
        << log;
    EXPECT_EQ(log.find("warning"), std::string::npos) << log;
  }
}

TEST(PipelineCli, IdenticalPointsAskForARadius) {
  const std::string dir = simfilter_test::temp_dir();
  const std::string in = dir + "/same.ply", out = dir + "/out.ply";
  write_cloud(in, make_cloud(std::vector<double>(200, 1.5), std::vector<double>(200, -2.0),
                             std::vector<double>(200, 0.25)));
  std::string log;
  EXPECT_EQ(simfilter_test::run_cli("denoise '" + in + "' -o '" + out + "'", &log), 4) << log;
  EXPECT_NE(log.find("give the radius (--radius)"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));
  ASSERT_EQ(simfilter_test::run_cli("-q denoise '" + in + "' -o '" + out + "' --radius 0.1", &log),
            0)
      << log;
  const PointCloud r = read_cloud(out);
  ASSERT_EQ(r.size(), 200u);
  for (std::size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r.absolute(i, 0), 1.5) << i;
    EXPECT_EQ(r.absolute(i, 1), -2.0) << i;
    EXPECT_EQ(r.absolute(i, 2), 0.25) << i;
  }
}

}  // namespace
