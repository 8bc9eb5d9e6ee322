// test_reference_geom.cpp: the shared float32 geometry of kernels/common/sf_geom.h against Eigen.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <random>

#include "common/sf_geom.h"

namespace {

Eigen::Matrix3d to_eigen(const sf_sym3& m) {
  Eigen::Matrix3d a;
  a << m.a00, m.a01, m.a02, m.a01, m.a11, m.a12, m.a02, m.a12, m.a22;
  return a;
}

// Random symmetric matrix with a chosen spectrum and random rotation.
sf_sym3 random_sym(std::mt19937& rng, double l0, double l1, double l2) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix3d q =
      Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
  Eigen::Matrix3d a = q * Eigen::Vector3d(l0, l1, l2).asDiagonal() * q.transpose();
  sf_sym3 m;
  m.a00 = float(a(0, 0));
  m.a01 = float(a(0, 1));
  m.a02 = float(a(0, 2));
  m.a11 = float(a(1, 1));
  m.a12 = float(a(1, 2));
  m.a22 = float(a(2, 2));
  return m;
}

TEST(SfGeom, EigenMatchesEigenLibraryOnRandomMatrices) {
  const unsigned seed = 20120616;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst_val = 0.0, worst_res = 0.0, worst_orth = 0.0;
  for (int t = 0; t < 20000; ++t) {
    // Spread of scales (covariances of radius 1e-3 .. 1e3 balls) and of eigen-gaps.
    const double scale = std::pow(10.0, 6.0 * u(rng));
    double l[3] = {u(rng) * scale, u(rng) * scale, u(rng) * scale};
    if (t % 5 == 0) l[1] = l[0];  // repeated eigenvalue
    const sf_sym3 m = random_sym(rng, l[0], l[1], l[2]);
    const Eigen::Matrix3d a = to_eigen(m);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(a);
    const sf_eig3 e = sf_eig_sym3(m);
    const double norm = a.norm();
    for (int k = 0; k < 3; ++k) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " trial " + std::to_string(t));
      worst_val = std::max(worst_val, std::abs(e.val[k] - es.eigenvalues()(k)) / norm);
      const Eigen::Vector3d v(e.vec[k].x, e.vec[k].y, e.vec[k].z);
      worst_res = std::max(worst_res, (a * v - e.val[k] * v).norm() / norm);
      for (int j = 0; j < 3; ++j) {
        const Eigen::Vector3d w(e.vec[j].x, e.vec[j].y, e.vec[j].z);
        worst_orth = std::max(worst_orth, std::abs(v.dot(w) - (j == k ? 1.0 : 0.0)));
      }
    }
    ASSERT_LE(e.val[0], e.val[1]);
    ASSERT_LE(e.val[1], e.val[2]);
  }
  // float32 has eps 6e-8; a few roundings per rotation over 6 sweeps stay well under 1e-6.
  EXPECT_LT(worst_val, 1e-6) << "seed " << seed;
  EXPECT_LT(worst_res, 2e-6) << "seed " << seed;
  EXPECT_LT(worst_orth, 2e-6) << "seed " << seed;
}

TEST(SfGeom, EigenOfDiagonalAndZeroMatrices) {
  sf_sym3 m = sf_sym3_zero();
  m.a00 = 3.f;
  m.a11 = 1.f;
  m.a22 = 2.f;
  sf_eig3 e = sf_eig_sym3(m);
  EXPECT_EQ(e.val[0], 1.f);
  EXPECT_EQ(e.val[1], 2.f);
  EXPECT_EQ(e.val[2], 3.f);
  EXPECT_EQ(e.vec[0].y, 1.f);
  EXPECT_EQ(e.vec[1].z, 1.f);
  EXPECT_EQ(e.vec[2].x, 1.f);
  e = sf_eig_sym3(sf_sym3_zero());
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(e.val[k], 0.f);
    EXPECT_EQ(sf_norm(e.vec[k]), 1.f);
  }
}

TEST(SfGeom, EigenvectorSignIsCanonical) {
  // Largest-magnitude component positive, whatever the input's rotation.
  std::mt19937 rng(7);
  for (int t = 0; t < 1000; ++t) {
    const sf_eig3 e = sf_eig_sym3(random_sym(rng, 1.0, 2.0, 5.0));
    for (int k = 0; k < 3; ++k) {
      const float c[3] = {e.vec[k].x, e.vec[k].y, e.vec[k].z};
      int big = 0;
      for (int j = 1; j < 3; ++j)
        if (std::abs(c[j]) > std::abs(c[big])) big = j;
      EXPECT_GT(c[big], 0.f) << "seed 7 trial " << t;
    }
  }
}

TEST(SfGeom, FallbackTangentIsUnitAndTangent) {
  std::mt19937 rng(11);
  std::normal_distribution<float> g(0.f, 1.f);
  for (int t = 0; t < 1000; ++t) {
    const sf_vec3 n = sf_normalize(sf_v3(g(rng), g(rng), g(rng)));
    const sf_vec3 f = sf_fallback_tangent(n);
    EXPECT_NEAR(sf_norm(f), 1.f, 1e-6f) << "seed 11 trial " << t;
    EXPECT_NEAR(sf_dot(f, n), 0.f, 1e-6f) << "seed 11 trial " << t;
  }
  // Axis least aligned with n = (0, 0, 1) is x (first on ties).
  const sf_vec3 f = sf_fallback_tangent(sf_v3(0.f, 0.f, 1.f));
  EXPECT_EQ(f.x, 1.f);
  EXPECT_EQ(f.y, 0.f);
}

TEST(SfGeom, OrientationRuleEvenAndOddGrids) {
  // G = 4: keep-quadrant nodes i, j in {2, 3}; flipped quadrant i, j in {0, 1}.
  float d[16] = {0};
  d[SF_NODE(3, 3, 4)] = 1.f;  // variance in the first quadrant: keep
  EXPECT_EQ(sf_orientation_flip(d, 4), 0);
  float e[16] = {0};
  e[SF_NODE(0, 1, 4)] = 1.f;  // variance only in the opposite quadrant: flip
  EXPECT_EQ(sf_orientation_flip(e, 4), 1);
  float z[16] = {0};
  EXPECT_EQ(sf_orientation_flip(z, 4), 0);  // tie keeps the frame
  // G = 3: x >= 0, y >= 0 is i, j in {1, 2}; flipped is i, j in {0, 1}; the centre is in both.
  float f[9] = {0};
  f[SF_NODE(2, 2, 3)] = 1.f;
  EXPECT_EQ(sf_orientation_flip(f, 3), 0);
  float h[9] = {0};
  h[SF_NODE(0, 0, 3)] = 1.f;
  EXPECT_EQ(sf_orientation_flip(h, 3), 1);
  // After rotating, the rule keeps: the rule applied to the rotated grid never flips again.
  sf_rotate180(h, 3);
  EXPECT_EQ(h[SF_NODE(2, 2, 3)], 1.f);
  EXPECT_EQ(sf_orientation_flip(h, 3), 0);
}

// A linear field has equal quadrant variances (a tie that rounding would decide): the quadrant
// with the larger mean goes first, whichever way the field is seen; so does a field whose
// variances differ by less than the relative tie margin SF_FLIP_TIE.
TEST(SfGeom, OrientationRuleBreaksLinearFieldTiesByTheMean) {
  float d[16];
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) d[SF_NODE(i, j, 4)] = 0.1f * i + 0.2f * j;  // rises along +t1 +t2
  EXPECT_EQ(sf_orientation_flip(d, 4), 0);
  sf_rotate180(d, 4);  // seen from the flipped frame: it falls, so the rule flips back
  EXPECT_EQ(sf_orientation_flip(d, 4), 1);
  // A variance 5e-6 larger (relative) in the flipped quadrant is a tie: the mean keeps the frame.
  float e[16];
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) e[SF_NODE(i, j, 4)] = 0.1f * i + 0.2f * j;
  e[SF_NODE(0, 0, 4)] -= 1e-6f;
  EXPECT_EQ(sf_orientation_flip(e, 4), 0);
  // Beyond the margin the variance decides, against the mean.
  e[SF_NODE(0, 0, 4)] -= 0.05f;
  EXPECT_EQ(sf_orientation_flip(e, 4), 1);
}

TEST(SfGeom, CholeskySolvesSpdSystem) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int n = 32;
  Eigen::MatrixXd m(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) m(i, j) = u(rng);
  Eigen::MatrixXd a = m * m.transpose() + n * Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) b(i) = u(rng);
  std::vector<float> af(n * n), bf(n);
  for (int i = 0; i < n; ++i) {
    bf[i] = float(b(i));
    for (int j = 0; j < n; ++j) af[i * n + j] = float(a(i, j));
  }
  ASSERT_EQ(sf_cholesky_solve(af.data(), bf.data(), n), 1);
  const Eigen::VectorXd x = a.ldlt().solve(b);
  for (int i = 0; i < n; ++i) EXPECT_NEAR(bf[i], x(i), 1e-5 * x.cwiseAbs().maxCoeff()) << i;
  // Not positive definite: reported.
  float bad[4] = {1.f, 2.f, 2.f, 1.f}, rhs[2] = {1.f, 1.f};
  EXPECT_EQ(sf_cholesky_solve(bad, rhs, 2), 0);
}

// sf_exp (the exp() host and device share) against exp in double: within 2 ulp over the range
// the filter uses (every float in [-87, 0] stepped by 2^-12, plus a few in (0, 88]), exact at 0,
// 0 below FLT_MIN, NaN kept.
TEST(SfGeom, ExpIsWithinTwoUlp) {
  double worst = 0.0;
  float worst_x = 0.f;
  auto check = [&](float x) {
    const double want = std::exp(static_cast<double>(x));
    const double ulp = std::ldexp(1.0, std::ilogb(static_cast<float>(want)) - 23);
    const double err = std::fabs(static_cast<double>(sf_exp(x)) - want) / ulp;
    if (err > worst) worst = err, worst_x = x;
  };
  for (int i = -87 * 4096; i <= 0; ++i) check(static_cast<float>(i) / 4096.f);
  for (float x : {1e-30f, 1e-7f, 0.25f, 0.5f, 1.f, 10.f, 50.f, 87.9f}) check(x);
  std::printf("  sf_exp: worst %.3f ulp at x = %.9g\n", worst, worst_x);
  EXPECT_LE(worst, 2.0) << "at x = " << worst_x;
  EXPECT_EQ(sf_exp(0.f), 1.f);
  EXPECT_EQ(sf_exp(-87.5f), 0.f);
  EXPECT_EQ(sf_exp(-1e30f), 0.f);
  EXPECT_TRUE(std::isinf(sf_exp(100.f)));
  EXPECT_TRUE(std::isnan(sf_exp(std::nanf(""))));
  EXPECT_GE(sf_exp(-86.99f), FLT_MIN);  // no denormal results
}

// The MCM taper weight: 1 inside (1 - taper) r, linear in d^2 to exactly 0 at r, and off (0) for
// a zero taper.
TEST(SfGeom, TaperWeightIsContinuousAndZeroOnTheBoundary) {
  const float r = 0.3f, r2 = r * r;
  const float inv = sf_taper_inv_shell(r, 0.1f);
  ASSERT_GT(inv, 0.f);
  EXPECT_EQ(sf_taper_weight(r2, r2, inv), 0.f);
  EXPECT_EQ(sf_taper_weight(0.f, r2, inv), 1.f);
  const float rin = 0.9f * r;
  EXPECT_NEAR(sf_taper_weight(rin * rin, r2, inv), 1.f, 1e-5f);
  const float mid = 0.5f * (rin * rin + r2);
  EXPECT_NEAR(sf_taper_weight(mid, r2, inv), 0.5f, 1e-5f);
  float prev = 1.f;  // non-increasing in d^2
  for (int i = 0; i <= 1000; ++i) {
    const float w = sf_taper_weight(r2 * static_cast<float>(i) / 1000.f, r2, inv);
    EXPECT_LE(w, prev) << i;
    prev = w;
  }
  EXPECT_EQ(sf_taper_inv_shell(r, 0.f), 0.f);
}

}  // namespace
