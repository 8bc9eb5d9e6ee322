// test_visibility.cpp: the sides of a closed thin part read from outside (visibility_sides), and
// denoise keeping them apart on bare points; open sheets, seen from both sides, left as they were.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "simfilter/cloud.hpp"
#include "simfilter/denoise.hpp"
#include "simfilter/io.hpp"
#include "simfilter/octree.hpp"
#include "support/test_support.hpp"

namespace {

constexpr double kGap = 0.02;          // the plate's faces: z = 0 and z = kGap
constexpr double kNoise = kGap / 2.5;  // the faces 2.5 noise deviations apart: no wall test
constexpr int kPerFace = 4000;         // points per unit-square face
constexpr float kRadius = 0.0345f;     // about 30 points over both faces (test_thin_walls)
constexpr double kDecisive = 0.6;      // denoise's threshold for the sides (denoise.cpp)

// A closed plate, [0, 1]^2 x [0, kGap], sampled by area with isotropic noise: face 0 (bottom,
// outward normal -z), face 1 (top, +z), label 2 on the four rims. `closed` false: the two
// faces alone, an open pair of sheets.
struct Plate {
  std::vector<double> x, y, z;
  std::vector<int> face;
};

Plate plate(unsigned seed, bool closed = true, int faces = 2) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> e(0.0, kNoise);
  Plate p;
  auto add = [&](double x, double y, double z, int f) {
    p.x.push_back(x + e(g));
    p.y.push_back(y + e(g));
    p.z.push_back(z + e(g));
    p.face.push_back(f);
  };
  for (int f = 0; f < faces; ++f)
    for (int i = 0; i < kPerFace; ++i) add(u(g), u(g), f * kGap, f);
  if (closed)  // rims: 4 x kGap of area against 1 per face
    for (int i = 0; i < static_cast<int>(4 * kGap * kPerFace); ++i) {
      const double t = u(g), h = u(g) * kGap;
      switch (i % 4) {
        case 0:
          add(t, 0.0, h, 2);
          break;
        case 1:
          add(t, 1.0, h, 2);
          break;
        case 2:
          add(0.0, t, h, 2);
          break;
        default:
          add(1.0, t, h, 2);
      }
    }
  return p;
}

simfilter::Octree tree_of(const Plate& p, std::vector<float>& x, std::vector<float>& y,
                          std::vector<float>& z) {
  x.assign(p.x.begin(), p.x.end());
  y.assign(p.y.begin(), p.y.end());
  z.assign(p.z.begin(), p.z.end());
  simfilter::Octree tree;
  tree.build(x.data(), y.data(), z.data(), x.size(), kRadius);
  return tree;
}

// RMS distance of the face points (rims left out) to the plate's nearer face, the bench's
// point-to-surface error, in the cloud's units.
double face_rms(const simfilter::PointCloud& c, const Plate& p) {
  double ss = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (p.face[i] == 2) continue;
    const double z = c.origin[2] + static_cast<double>(c.z[i]);
    ss += std::pow(std::min(std::abs(z), std::abs(z - kGap)), 2);
    ++n;
  }
  return std::sqrt(ss / static_cast<double>(n));
}

simfilter::DenoiseReport denoise_plate(simfilter::PointCloud& c, bool visibility) {
  simfilter::DenoiseParams p;
  p.backend = simfilter::Backend::Reference;
  p.radius = kRadius;
  p.base = simfilter::SmoothBase::Bilateral;  // the base the sides apply to
  p.visibility_sides = visibility;
  return simfilter::denoise(c, p);
}

}  // namespace

// Each face of a closed plate is seen from its own side: its points' side normals face away from
// the other face, which lies within the noise of them, and the cloud reads as closed.
TEST(Visibility, TheFacesOfAClosedThinPlateFaceAwayFromEachOther) {
  const unsigned seed = 7100;
  const Plate p = plate(seed);
  std::vector<float> x, y, z;
  const simfilter::Octree tree = tree_of(p, x, y, z);
  const simfilter::VisibilitySides v = simfilter::visibility_sides(tree, kRadius, kDecisive, 2);
  ASSERT_EQ(v.x.size(), tree.num_points()) << "decisive " << v.decisive << "; seed " << seed;
  EXPECT_GE(v.decisive, kDecisive) << "seed " << seed;
  std::size_t right[2] = {0, 0}, count[2] = {0, 0};
  for (std::size_t k = 0; k < tree.num_points(); ++k) {
    const int f = p.face[tree.order()[k]];
    if (f == 2) continue;
    ++count[f];
    right[f] += (f == 0 ? v.z[k] < -0.5f : v.z[k] > 0.5f) ? 1 : 0;
  }
  // Measured at this seed: 0.852 / 0.861 (decisive 0.690). A point that its noise drew past
  // the plate's middle (11 % at 2.5 deviations) is seen from the other face's side; rim and
  // corner balls mix both.
  for (int f = 0; f < 2; ++f) {
    const double share = static_cast<double>(right[f]) / static_cast<double>(count[f]);
    std::printf("  face %d: %.3f of the side normals face out (decisive %.3f)\n", f, share,
                v.decisive);
    EXPECT_GT(share, 0.8) << "face " << f << "; seed " << seed;
  }
  // The same bits on one worker as on two (a max per pixel, votes summed in view order).
  const simfilter::VisibilitySides one = simfilter::visibility_sides(tree, kRadius, kDecisive, 1);
  EXPECT_EQ(one.decisive, v.decisive) << "seed " << seed;
  EXPECT_EQ(one.x, v.x) << "seed " << seed;
  EXPECT_EQ(one.z, v.z) << "seed " << seed;
}

// An open sheet is seen from both sides: undecided, and no sides are computed.
TEST(Visibility, AnOpenSheetIsSeenFromBothSides) {
  const unsigned seed = 7200;
  const Plate p = plate(seed, false, 1);
  std::vector<float> x, y, z;
  const simfilter::Octree tree = tree_of(p, x, y, z);
  const simfilter::VisibilitySides v = simfilter::visibility_sides(tree, kRadius, kDecisive);
  EXPECT_LT(v.decisive, 0.3) << "seed " << seed;
  EXPECT_TRUE(v.x.empty()) << "seed " << seed;
  // Asked for no threshold, it returns the sides anyway.
  EXPECT_EQ(simfilter::visibility_sides(tree, kRadius, 0.0).x.size(), tree.num_points());
}

// Bare points of a closed plate thinner than the ball: denoise reads the sides from visibility
// and keeps the faces apart, as oriented input normals would.
TEST(Visibility, BarePointsKeepTheFacesOfAClosedThinPlateApart) {
  const unsigned seed = 7300;
  const Plate p = plate(seed);
  const simfilter::PointCloud in = simfilter::make_cloud(p.x, p.y, p.z);
  simfilter::PointCloud on = in, off = in;
  const simfilter::DenoiseReport rep = denoise_plate(on, true);
  const simfilter::DenoiseReport rep_off = denoise_plate(off, false);
  EXPECT_TRUE(rep.sides) << "seed " << seed;
  EXPECT_EQ(rep.sides_from, "visibility") << "seed " << seed;
  EXPECT_GE(rep.visibility, kDecisive) << "seed " << seed;
  EXPECT_EQ(rep.wall_gap, 0.0) << "seed " << seed;  // too close for the wall test
  EXPECT_FALSE(rep_off.sides) << "seed " << seed;
  EXPECT_LT(rep_off.visibility, 0.0) << "not read; seed " << seed;
  ASSERT_EQ(on.size(), in.size());
  const double noisy = face_rms(in, p), kept = face_rms(on, p), mixed = face_rms(off, p);
  // Measured at this seed: 0.474 of the input's with the sides, 1.128 without (the bilateral
  // base draws both faces to the middle, 1.25 noise deviations from either).
  std::printf("  RMS to the nearer face / input's: visibility %.3f, off %.3f\n", kept / noisy,
              mixed / noisy);
  EXPECT_LT(kept, 0.6 * noisy) << "seed " << seed;
  EXPECT_LT(kept, 0.8 * mixed) << "seed " << seed;
}

// An open sheet is seen from both sides: the sides stay off and the output is the one without
// the reading, bit for bit. (Two open sheets within the ball of each other read as a plate.)
TEST(Visibility, AnOpenSheetKeepsTheOutputWithoutTheReading) {
  const unsigned seed = 7400;
  const Plate p = plate(seed, false, 1);
  const simfilter::PointCloud in = simfilter::make_cloud(p.x, p.y, p.z);
  simfilter::PointCloud on = in, off = in;
  const simfilter::DenoiseReport rep = denoise_plate(on, true);
  denoise_plate(off, false);
  EXPECT_FALSE(rep.sides) << "seed " << seed;
  EXPECT_GE(rep.visibility, 0.0) << "read; seed " << seed;
  EXPECT_LT(rep.visibility, kDecisive) << "seed " << seed;
  EXPECT_EQ(on.x, off.x) << "seed " << seed;
  EXPECT_EQ(on.y, off.y) << "seed " << seed;
  EXPECT_EQ(on.z, off.z) << "seed " << seed;
}

// The CLI reports where the sides came from and the reading; --visibility-sides 0 turns the
// reading off.
TEST(Visibility, CliReportsTheSidesFromVisibilityAndZeroTurnsThemOff) {
  const unsigned seed = 7500;
  const std::string in = simfilter_test::tmp("visibility_in.ply");
  const std::string out = simfilter_test::tmp("visibility_out.ply");
  const Plate p = plate(seed);
  simfilter::write_cloud(in, simfilter::make_cloud(p.x, p.y, p.z));
  const std::string base =
      simfilter_test::reference_denoise_args(in, out, kRadius) + " --base bilateral";
  std::string text;
  ASSERT_EQ(simfilter_test::run_cli(base, &text), 0) << text;
  EXPECT_NE(text.find("\"sides\":\"yes\""), std::string::npos) << text << "\nseed " << seed;
  EXPECT_NE(text.find("\"sides_from\":\"visibility\""), std::string::npos)
      << text << "\nseed " << seed;
  EXPECT_GE(simfilter_test::json_number(text, "visibility"), kDecisive) << text;
  ASSERT_EQ(simfilter_test::run_cli(base + " --visibility-sides 0", &text), 0) << text;
  EXPECT_NE(text.find("\"sides\":\"no\""), std::string::npos) << text << "\nseed " << seed;
  EXPECT_EQ(text.find("\"visibility\""), std::string::npos) << text << "\nseed " << seed;
  EXPECT_NE(simfilter_test::run_cli(base + " --visibility-sides 2", &text), 0) << text;
}
