// test_thin_walls.cpp: walls thinner than the ball (two noisy sheets inside one ball) found by
// detect_thin_walls, and kept apart by denoise, which MCM would pull together.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "simfilter/cloud.hpp"
#include "simfilter/denoise.hpp"
#include "simfilter/io.hpp"
#include "simfilter/octree.hpp"
#include "support/test_support.hpp"

namespace {

constexpr int kPerSheet = 4000;        // points per unit-square sheet
constexpr double kGap = 0.02;          // the wall: sheets z = 0 and z = kGap
constexpr double kNoise = kGap / 6.0;  // every coordinate; the sheets lie 6 deviations apart
// The ball of 30 points on two sheets: 2 pi r^2 x 4000 = 30, so r = 0.0345 > kGap, and each
// ball holds both sheets.
constexpr float kRadius = 0.0345f;

struct Slab {
  std::vector<double> x, y, z;
  std::vector<int> sheet;  // 0 or 1: which sheet the point was drawn on
};

Slab slab(unsigned seed, int sheets, double noise = kNoise) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> e(0.0, noise);
  Slab s;
  for (int k = 0; k < sheets; ++k)
    for (int i = 0; i < kPerSheet; ++i) {
      s.x.push_back(u(g) + e(g));
      s.y.push_back(u(g) + e(g));
      s.z.push_back(k * kGap + e(g));
      s.sheet.push_back(k);
    }
  return s;
}

simfilter::ThinWalls walls_of(const Slab& s) {
  std::vector<float> x(s.x.begin(), s.x.end()), y(s.y.begin(), s.y.end()),
      z(s.z.begin(), s.z.end());
  simfilter::Octree tree;
  tree.build(x.data(), y.data(), z.data(), x.size(), kRadius);
  return simfilter::detect_thin_walls(tree, kRadius);
}

// Mean height of each sheet's points and their RMS distance to their own true sheet.
struct Sheets {
  double separation = 0.0, rms = 0.0;
};

Sheets sheets_of(const simfilter::PointCloud& c, const Slab& s) {
  double sum[2] = {0, 0}, n[2] = {0, 0}, ss = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double z = c.origin[2] + static_cast<double>(c.z[i]);
    sum[s.sheet[i]] += z;
    n[s.sheet[i]] += 1;
    ss += std::pow(z - s.sheet[i] * kGap, 2);
  }
  return {sum[1] / n[1] - sum[0] / n[0], std::sqrt(ss / static_cast<double>(c.size()))};
}

}  // namespace

TEST(ThinWalls, OneNoisySheetIsNotAWall) {
  const unsigned seed = 6100;
  const simfilter::ThinWalls w = walls_of(slab(seed, 1));
  EXPECT_GT(w.balls, 3000u) << "seed " << seed;
  // A Gaussian slab's best two-group split reads over the separation threshold in 2-5 % of
  // its balls (bench/quality); the cloud counts as walls above 10 %.
  EXPECT_LT(w.fraction, 0.06) << "seed " << seed;
}

TEST(ThinWalls, TwoSheetsInOneBallAreFoundWithTheirGap) {
  const unsigned seed = 6200;
  const simfilter::ThinWalls w = walls_of(slab(seed, 2));
  // 40 % of the balls at this seed: in the rest the split is blurred by the normal's tilt or
  // one sheet holds under 20 % of the ball (near the squares' rim).
  EXPECT_GT(w.fraction, 0.3) << "seed " << seed;
  // The gap is read along the ball's PCA normal, which the other sheet tilts in a ball of 25
  // points (16 degrees at the median): 0.92 of the true gap at this seed, hence 15 %.
  EXPECT_NEAR(w.gap, kGap, 0.15 * kGap) << "seed " << seed;
}

TEST(ThinWalls, DenoiseKeepsTheSheetsApartWhereMcmPullsThemTogether) {
  const unsigned seed = 6300;
  const Slab s = slab(seed, 2);
  const simfilter::PointCloud in = simfilter::make_cloud(s.x, s.y, s.z);
  simfilter::DenoiseParams p;
  p.backend = simfilter::Backend::Reference;
  p.radius = kRadius;
  simfilter::PointCloud on = in;
  const simfilter::DenoiseReport rep = simfilter::denoise(on, p);
  EXPECT_NEAR(rep.wall_gap, kGap, 0.15 * kGap) << "seed " << seed;  // as above
  for (const int steps : rep.mcm_steps) EXPECT_EQ(steps, 0) << "bilateral base; seed " << seed;
  EXPECT_GT(rep.base_sigma_n, 0.0) << "seed " << seed;
  EXPECT_LE(rep.base_sigma_n, rep.wall_gap / 3.0) << "seed " << seed;
  EXPECT_EQ(rep.base, "bilateral") << "seed " << seed;
  EXPECT_EQ(rep.base_reason, "thin walls") << "seed " << seed;
  EXPECT_GT(rep.noise, 0.0) << "seed " << seed;  // the bilateral base's width reads it
  // Measured at this seed: the sheets 0.92 of the gap apart, 0.67 of the noise left, with the
  // sides from visibility (the two sheets read 0.70, as a thin plate seen from outside); 0.86
  // and 0.82 without them, where the normals, frames and descriptors see both sheets in every
  // ball.
  const Sheets kept = sheets_of(on, s), noisy = sheets_of(in, s);
  EXPECT_TRUE(rep.sides) << "seed " << seed;
  EXPECT_EQ(rep.sides_from, "visibility") << "seed " << seed;
  EXPECT_GT(kept.separation, 0.85 * kGap) << "seed " << seed;
  EXPECT_LT(kept.rms, 0.75 * noisy.rms) << "seed " << seed;

  p.thin_walls = false;  // MCM base: both sheets drawn to the middle
  p.output_collapse = 0.0;
  simfilter::PointCloud off = in;
  const simfilter::DenoiseReport rep_off = simfilter::denoise(off, p);
  EXPECT_EQ(rep_off.wall_gap, 0.0) << "seed " << seed;
  EXPECT_EQ(rep_off.base, "mcm") << "seed " << seed;
  // Measured: 0.03 of the gap apart, 2.9 x the noise (each sheet moved half the gap).
  const Sheets pulled = sheets_of(off, s);
  EXPECT_LT(pulled.separation, 0.25 * kGap) << "seed " << seed;
  EXPECT_GT(pulled.rms, 2.0 * noisy.rms) << "seed " << seed;

  // Without the wall test the output check still sees the sheets pulled together: the first
  // pass moved the points further than noise can, and it runs again on the bilateral base
  // (without the gap's cap on its width). Measured: 0.87 of the gap apart, with the sides from
  // visibility (0.33 without).
  p.output_collapse = simfilter::DenoiseParams().output_collapse;
  simfilter::PointCloud net = in;
  const simfilter::DenoiseReport rep_net = simfilter::denoise(net, p);
  EXPECT_EQ(rep_net.base_reason, "output collapse") << "seed " << seed;
  EXPECT_GT(rep_net.output_collapse_reading, p.output_collapse) << "seed " << seed;
  const Sheets caught = sheets_of(net, s);
  EXPECT_GT(caught.separation, 0.75 * kGap) << "seed " << seed;
  EXPECT_LT(caught.separation, kept.separation) << "seed " << seed;  // the wall test does better
}

TEST(ThinWalls, CliAndInfoReportTheWallsAndZeroTurnsTheTestOff) {
  const unsigned seed = 6400;
  const Slab s = slab(seed, 2);
  const std::string in = simfilter_test::tmp("walls_in.ply");
  const std::string out = simfilter_test::tmp("walls_out.ply");
  simfilter::write_cloud(in, simfilter::make_cloud(s.x, s.y, s.z));
  const std::string base = simfilter_test::reference_denoise_args(in, out, kRadius);
  std::string text;
  ASSERT_EQ(simfilter_test::run_cli(base, &text), 0) << text;
  EXPECT_NEAR(simfilter_test::json_number(text, "wall_gap"), kGap, 0.15 * kGap)
      << text << "\nseed " << seed;
  EXPECT_NE(text.find("\"mcm_steps\":\"0,0\""), std::string::npos) << text << "\nseed " << seed;
  EXPECT_NE(text.find("\"base\":\"bilateral\""), std::string::npos) << text << "\nseed " << seed;
  EXPECT_NE(text.find("\"base_reason\":\"thin walls\""), std::string::npos)
      << text << "\nseed " << seed;
  // `info` reads the same test at its k = 30 radius (about kRadius here).
  ASSERT_EQ(simfilter_test::run_cli("--json info " + in, &text), 0) << text;
  EXPECT_GT(simfilter_test::json_number(text, "thin_walls"), 0.1) << text << "\nseed " << seed;
  ASSERT_EQ(simfilter_test::run_cli(base + " --thin-walls 0", &text), 0) << text;
  EXPECT_EQ(simfilter_test::json_number(text, "wall_gap"), 0.0) << text << "\nseed " << seed;
  EXPECT_EQ(simfilter_test::json_number(text, "thin_walls"), 0.0) << text << "\nseed " << seed;
}

// A wall whose sheets lie closer than the thin-wall test can tell (2.5 noise deviations), each
// with its outward normal given, as a scanner or a mesh exports them (sheet 0 faces down, sheet
// 1 up), a share `flipped` of the normals' signs turned at random; `sheets` 1: sheet 0 alone.
struct CloseWall {
  Slab slab;
  simfilter::PointCloud cloud;
};

CloseWall close_wall(unsigned seed, double flipped, int sheets = 2) {
  constexpr double kClose = kGap / 2.5;  // noise deviation: the sheets 2.5 deviations apart
  CloseWall w;
  w.slab = slab(seed, sheets, kClose);
  std::mt19937_64 g(seed + 1);  // the flips, apart from the points
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<float> nz;
  for (int k : w.slab.sheet)
    nz.push_back((k == 0 ? -1.0f : 1.0f) * (u(g) < flipped ? -1.0f : 1.0f));
  w.cloud = simfilter::make_cloud(w.slab.x, w.slab.y, w.slab.z);
  for (const char* name : {"nx", "ny", "nz"}) {
    simfilter::Attribute a{name, simfilter::ScalarType::Float32, {}};
    a.bytes.assign(nz.size() * sizeof(float), 0);
    if (std::string(name) == "nz") std::memcpy(a.bytes.data(), nz.data(), a.bytes.size());
    w.cloud.attributes.push_back(a);
  }
  return w;
}

// denoise on the bilateral base (the base the sides apply to), sides on or off.
simfilter::DenoiseReport denoise_wall(simfilter::PointCloud& c, bool sides) {
  simfilter::DenoiseParams p;
  p.backend = simfilter::Backend::Reference;
  p.radius = kRadius;
  p.base = simfilter::SmoothBase::Bilateral;
  p.separate_sides = sides;
  return simfilter::denoise(c, p);
}

// With the input normals, the bilateral base leaves the other side out of each point's mean, so
// the sides stay apart.
TEST(ThinWalls, InputNormalsKeepTheSidesApartBelowTheWallTest) {
  const unsigned seed = 6500;
  const CloseWall w = close_wall(seed, 0.0);
  simfilter::PointCloud on = w.cloud, off = w.cloud;
  const simfilter::DenoiseReport rep = denoise_wall(on, true);
  EXPECT_TRUE(rep.sides) << "seed " << seed;
  EXPECT_EQ(rep.wall_gap, 0.0) << "seed " << seed;  // too close for the wall test
  // 0.72 at this seed: in a ball across the wall the nearest points of either side mix.
  EXPECT_GT(rep.sides_agreement, 0.6) << "seed " << seed;
  EXPECT_EQ(on.find("nz")->bytes, w.cloud.find("nz")->bytes) << "seed " << seed;  // kept
  EXPECT_FALSE(denoise_wall(off, false).sides) << "seed " << seed;
  // Measured at this seed: each point 0.39 of the input's RMS from its own sheet with the sides
  // apart, 0.64 without, where the mean weighs in the other side's points (the sheets' mean
  // heights stay 0.98 of the gap apart either way: the pull is symmetric).
  const Sheets noisy = sheets_of(w.cloud, w.slab), kept = sheets_of(on, w.slab),
               mixed = sheets_of(off, w.slab);
  EXPECT_LT(kept.rms, 0.5 * noisy.rms) << "seed " << seed;
  EXPECT_LT(kept.rms, 0.75 * mixed.rms) << "seed " << seed;
  EXPECT_GT(kept.separation, 0.9 * kGap) << "seed " << seed;
}

// A few flipped normals: the rest keep the sides apart. On a wall a flipped point agrees with
// the other side (near half of its ball, more than the quarter it takes to be trusted) and
// averages that side: the cost of the flips. Random signs: the cloud's normals are not oriented
// (fewer than half of the points agree with most of their 16 nearest), the sides stay off.
TEST(ThinWalls, FlippedInputNormalsAreTrustedOnlyWhereTheyAgree) {
  const unsigned seed = 6600;
  const CloseWall clean = close_wall(seed, 0.0), few = close_wall(seed, 0.05),
                  random = close_wall(seed, 0.5);
  simfilter::PointCloud c = clean.cloud, f = few.cloud, f_off = few.cloud, r = random.cloud,
                        r_off = random.cloud;
  denoise_wall(c, true);
  const simfilter::DenoiseReport rep_f = denoise_wall(f, true);
  denoise_wall(f_off, false);
  const simfilter::DenoiseReport rep_r = denoise_wall(r, true);
  denoise_wall(r_off, false);
  const Sheets noisy = sheets_of(clean.cloud, clean.slab), kept = sheets_of(c, clean.slab),
               kept_few = sheets_of(f, few.slab), mixed = sheets_of(f_off, few.slab);
  // Measured at this seed, RMS from each point's own sheet over the input's: 0.39 with the clean
  // normals, 0.60 with 5 % flipped, 0.73 with the sides off; agreement 0.67 (5 % flipped),
  // 0.39 (random signs).
  EXPECT_LT(kept_few.rms, 0.7 * noisy.rms) << "seed " << seed;
  EXPECT_TRUE(rep_f.sides) << "seed " << seed;
  EXPECT_LT(kept_few.rms, 1.7 * kept.rms) << "seed " << seed;
  EXPECT_LT(kept_few.rms, 0.9 * mixed.rms) << "seed " << seed;
  EXPECT_FALSE(rep_r.sides) << "seed " << seed;
  EXPECT_LT(rep_r.sides_agreement, 0.45) << "seed " << seed;
  EXPECT_EQ(r.x, r_off.x) << "seed " << seed;  // random signs: the sides-off output, bit for bit
  EXPECT_EQ(r.z, r_off.z) << "seed " << seed;
}

// The CLI reads the normals from the file, reports the sides and their agreement, and
// --separate-sides 0 turns them off.
TEST(ThinWalls, CliReportsTheSidesAndZeroTurnsThemOff) {
  const unsigned seed = 6700;
  const std::string in = simfilter_test::tmp("sides_in.ply");
  const std::string out = simfilter_test::tmp("sides_out.ply");
  simfilter::write_cloud(in, close_wall(seed, 0.0).cloud);
  const std::string base =
      simfilter_test::reference_denoise_args(in, out, kRadius) + " --base bilateral";
  std::string text;
  ASSERT_EQ(simfilter_test::run_cli(base, &text), 0) << text;
  EXPECT_NE(text.find("\"sides\":\"yes\""), std::string::npos) << text << "\nseed " << seed;
  EXPECT_GT(simfilter_test::json_number(text, "sides_agreement"), 0.6) << text << "\nseed " << seed;
  ASSERT_EQ(simfilter_test::run_cli(base + " --separate-sides 0", &text), 0) << text;
  EXPECT_NE(text.find("\"sides\":\"no\""), std::string::npos) << text << "\nseed " << seed;
  EXPECT_EQ(text.find("sides_agreement"), std::string::npos) << text << "\nseed " << seed;
}

// With trusted normals, balls holding the far side of a thin solid (opposite normals, behind)
// take the bilateral base where MCM would be kept; flipped signs on one sheet do not.
TEST(ThinWalls, OppositeNormalsBehindTakeTheBilateralBase) {
  const unsigned seed = 6800;
  simfilter::DenoiseParams p;
  p.backend = simfilter::Backend::Reference;
  p.radius = kRadius;
  p.mcm_stop = 0.0;  // MCM kept unless a check switches the base: only the normals' can here
  p.mcm_collapse = 0.0;
  simfilter::PointCloud wall = close_wall(seed, 0.0).cloud;
  const simfilter::DenoiseReport rep = simfilter::denoise(wall, p);
  EXPECT_GT(rep.sides_opposite, 0.35) << "seed " << seed;  // 0.95 at this seed
  EXPECT_EQ(rep.base, "bilateral") << "seed " << seed;
  EXPECT_EQ(rep.base_reason, "opposite normals") << "seed " << seed;
  EXPECT_TRUE(rep.sides) << "seed " << seed;
  // One sheet, a fifth of its signs flipped: the flipped points lie in front as often as
  // behind, and the sides stay on (most points agree with most of their nearest).
  simfilter::PointCloud sheet = close_wall(seed, 0.2, 1).cloud;
  const simfilter::DenoiseReport one = simfilter::denoise(sheet, p);
  EXPECT_GE(one.sides_agreement, 0.5) << "seed " << seed;
  EXPECT_LT(std::abs(one.sides_opposite), 0.1) << "seed " << seed;  // 0.02 (agreement 0.77)
  EXPECT_EQ(one.base, "mcm") << "seed " << seed;
  EXPECT_EQ(one.base_reason, "MCM kept") << "seed " << seed;
}
