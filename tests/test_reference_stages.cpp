// test_reference_stages.cpp: each reference stage on hand-made configurations with known answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <numeric>
#include <random>

#include "pipeline/stages.hpp"

namespace {

using simfilter::DescriptorValue;
using simfilter::Interpolation;
using simfilter::NormalOrientation;
using simfilter::Octree;
using namespace simfilter::pipeline;

// Buffers over a given smooth cloud (p = p_S, V = 0 unless set), in the octree's sorted order.
struct Rig {
  Octree tree;
  Buffers b;
  StageParams sp;
  std::unique_ptr<StageBackend> be = make_reference_backend();

  void load(const std::vector<float>& x, const std::vector<float>& y, const std::vector<float>& z) {
    b.resize(x.size(), sp.grid);
    b.px = b.sx = x;
    b.py = b.sy = y;
    b.pz = b.sz = z;
    std::iota(b.input_index.begin(), b.input_index.end(), 0u);
    tree.build(b.sx.data(), b.sy.data(), b.sz.data(), x.size(), sp.radius, 1);
    b.permute(tree.order());
  }
  // Working index of input point i.
  std::size_t slot(std::size_t i) const { return tree.rank()[i]; }
};

// A regular grid on the plane z = 0, spacing h, (2m+1)^2 points centred at the origin.
void plane_grid(int m, float h, std::vector<float>& x, std::vector<float>& y,
                std::vector<float>& z) {
  for (int j = -m; j <= m; ++j)
    for (int i = -m; i <= m; ++i) {
      x.push_back(static_cast<float>(i) * h);
      y.push_back(static_cast<float>(j) * h);
      z.push_back(0.f);
    }
}

TEST(ReferenceStages, McmProjectsOnTheRegressionPlaneOfTheBall) {
  // Grid plane plus the centre point raised by hc: by symmetry the ball's regression plane is
  // z = hc / k (k = ball count), normal exactly z, so the centre moves to hc / k.
  Rig rig;
  rig.sp.radius = 0.35f;
  std::vector<float> x, y, z;
  plane_grid(6, 0.1f, x, y, z);
  const std::size_t centre = x.size() / 2;
  const float hc = 0.05f;
  z[centre] = hc;
  rig.load(x, y, z);
  rig.be->mcm_step(rig.tree, rig.sp, rig.b);
  std::vector<std::uint32_t> ball;
  rig.tree.ball(0.f, 0.f, hc, rig.sp.radius, ball);
  const std::size_t k = rig.slot(centre);
  EXPECT_NEAR(rig.b.sz[k], hc / static_cast<float>(ball.size()), 1e-7f) << ball.size();
  EXPECT_NEAR(rig.b.sx[k], 0.f, 1e-7f);
  EXPECT_NEAR(rig.b.sy[k], 0.f, 1e-7f);
  EXPECT_EQ(rig.b.flags[k], 0);
}

// With the ball-boundary taper a neighbour exactly on the ball's boundary (|q - p| = r) has weight
// 0: p's projection is bit-identical with q moved just outside. Without the taper q is a full
// member and p moves differently: the discontinuity the taper removes.
TEST(ReferenceStages, McmTaperGivesBoundaryNeighboursZeroWeight) {
  auto centre_after_step = [](float taper, float qx) {
    Rig rig;
    rig.sp.radius = 0.25f;
    rig.sp.mcm_taper = taper;
    std::vector<float> x, y, z;
    plane_grid(6, 0.1f, x, y, z);
    const std::size_t centre = x.size() / 2;
    const float hc = 0.05f;
    z[centre] = hc;
    x.push_back(qx);  // q level with the centre, at distance qx (inside the grid's box)
    y.push_back(0.f);
    z.push_back(hc);
    rig.load(x, y, z);
    rig.be->mcm_step(rig.tree, rig.sp, rig.b);
    const std::size_t k = rig.slot(centre);
    return std::array<float, 3>{rig.b.sx[k], rig.b.sy[k], rig.b.sz[k]};
  };
  const float r = 0.25f, outside = std::nextafter(r * 1.0001f, 1.f);
  EXPECT_EQ(centre_after_step(0.1f, r), centre_after_step(0.1f, outside));
  EXPECT_NE(centre_after_step(0.f, r), centre_after_step(0.f, outside));
  // Just inside the boundary q has a small weight: the move is small but not zero.
  const auto in = centre_after_step(0.1f, 0.249f), out = centre_after_step(0.1f, outside);
  EXPECT_NE(in, out);
  EXPECT_LT(std::fabs(in[2] - out[2]), 0.1f * std::fabs(centre_after_step(0.f, r)[2] - out[2]));
}

TEST(ReferenceStages, IsolatedPointsStayAndAreFlagged) {
  Rig rig;
  rig.sp.radius = 0.15f;
  std::vector<float> x, y, z;
  plane_grid(3, 0.1f, x, y, z);
  x.push_back(5.f);  // far from everything: a ball of one
  y.push_back(5.f);
  z.push_back(5.f);
  x.push_back(5.1f);  // a pair: ball of two
  y.push_back(5.f);
  z.push_back(5.f);
  rig.load(x, y, z);
  rig.be->mcm_step(rig.tree, rig.sp, rig.b);
  rig.be->normals(rig.tree, rig.sp, rig.b);
  for (std::size_t i = x.size() - 2; i < x.size(); ++i) {
    const std::size_t k = rig.slot(i);
    EXPECT_EQ(rig.b.sx[k], x[i]);
    EXPECT_EQ(rig.b.sy[k], y[i]);
    EXPECT_EQ(rig.b.sz[k], z[i]);
    EXPECT_TRUE(rig.b.flags[k] & SF_FLAG_ISOLATED_MCM);
    EXPECT_TRUE(rig.b.flags[k] & SF_FLAG_ISOLATED);
  }
  EXPECT_EQ(rig.b.flags[rig.slot(x.size() / 2 - 1)], 0);
}

TEST(ReferenceStages, NormalsFollowTheOrientationConvention) {
  // Unit sphere, dense: the PCA normal is radial; away from the centroid is outwards, towards a
  // viewpoint at the centre is inwards.
  std::mt19937 rng(5);
  std::normal_distribution<float> g(0.f, 1.f);
  std::vector<float> x, y, z;
  for (int i = 0; i < 6000; ++i) {
    const sf_vec3 p = sf_normalize(sf_v3(g(rng), g(rng), g(rng)));
    x.push_back(p.x);
    y.push_back(p.y);
    z.push_back(p.z);
  }
  for (NormalOrientation o :
       {NormalOrientation::AwayFromCentroid, NormalOrientation::TowardsViewpoint}) {
    Rig rig;
    rig.sp.radius = 0.12f;
    rig.sp.orientation = o;
    rig.load(x, y, z);
    rig.be->normals(rig.tree, rig.sp, rig.b);
    const float sign = o == NormalOrientation::AwayFromCentroid ? 1.f : -1.f;
    for (std::size_t k = 0; k < rig.b.n; ++k) {
      const sf_vec3 n = sf_v3(rig.b.nx[k], rig.b.ny[k], rig.b.nz[k]);
      const sf_vec3 p = sf_v3(rig.b.sx[k], rig.b.sy[k], rig.b.sz[k]);
      ASSERT_NEAR(sf_norm(n), 1.f, 1e-6f);
      // Chord effect: a ball of radius r on the unit sphere tilts the fit by < r^2 / 2.
      ASSERT_GT(sign * sf_dot(n, p), 0.99f) << "seed 5 point " << k;
    }
  }
}

TEST(ReferenceStages, PrincipalDirectionOnACylinderIsCircumferential) {
  // Cylinder of radius 0.5 around z: curvature 2 around the circumference, 0 along the axis.
  // t1 (largest eigenvalue of the normal covariance) must be horizontal and tangent.
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<float> x, y, z;
  const float R = 0.5f;
  for (int i = 0; i < 20000; ++i) {
    const float a = 6.2831853f * u(rng);
    x.push_back(R * std::cos(a));
    y.push_back(R * std::sin(a));
    z.push_back(2.f * u(rng) - 1.f);
  }
  Rig rig;
  rig.sp.radius = 0.08f;
  rig.load(x, y, z);
  rig.be->normals(rig.tree, rig.sp, rig.b);
  rig.be->frames(rig.tree, rig.sp, rig.b);
  int checked = 0;
  for (std::size_t k = 0; k < rig.b.n; ++k) {
    if (std::fabs(rig.b.sz[k]) > 0.8f) continue;  // away from the open ends
    const sf_vec3 t1 = sf_v3(rig.b.t1x[k], rig.b.t1y[k], rig.b.t1z[k]);
    const sf_vec3 n = sf_v3(rig.b.nx[k], rig.b.ny[k], rig.b.nz[k]);
    const sf_vec3 circ = sf_normalize(sf_v3(-rig.b.sy[k], rig.b.sx[k], 0.f));
    EXPECT_FALSE(rig.b.flags[k] & SF_FLAG_DEGENERATE) << "seed 17 point " << k;
    ASSERT_NEAR(sf_norm(t1), 1.f, 1e-5f);
    ASSERT_LT(std::fabs(sf_dot(t1, n)), 1e-5f);
    // Random sampling perturbs the normal covariance: allow 0.1 rad (|cos| > 0.995).
    ASSERT_GT(std::fabs(sf_dot(t1, circ)), 0.995f) << "seed 17 point " << k;
    ++checked;
  }
  EXPECT_GT(checked, 15000);
}

TEST(ReferenceStages, FlatFramesAreDegenerateWithTheFallbackTangent) {
  Rig rig;
  rig.sp.radius = 0.25f;
  rig.sp.orientation = NormalOrientation::TowardsViewpoint;
  rig.sp.orient_point[2] = 10.f;
  std::vector<float> x, y, z;
  plane_grid(10, 0.05f, x, y, z);
  rig.load(x, y, z);
  rig.be->normals(rig.tree, rig.sp, rig.b);
  rig.be->frames(rig.tree, rig.sp, rig.b);
  for (std::size_t k = 0; k < rig.b.n; ++k) {
    EXPECT_EQ(rig.b.nz[k], 1.f);
    EXPECT_TRUE(rig.b.flags[k] & SF_FLAG_DEGENERATE);
    EXPECT_EQ(rig.b.t1x[k], 1.f);  // the x axis is the least aligned with z (first on ties)
  }
}

// Flat grid around the origin with a known height field V = (0, 0, f(x, y)), normal +z, frame
// (x, y, z); returns the descriptor of the centre point and its t1.
std::vector<float> descriptor_of(const std::function<float(float, float)>& f, Interpolation it,
                                 sf_vec3* t1_out = nullptr, int grid = 4, float h = 0.025f) {
  Rig rig;
  rig.sp.radius = 0.3f;
  rig.sp.grid = grid;
  rig.sp.interpolation = it;
  rig.sp.rbf_samples = kMaxRbfSamples;
  rig.sp.rbf_ridge = 1e-3f;  // noise-free fields: a small ridge, so the solve interpolates
  rig.sp.orientation = NormalOrientation::TowardsViewpoint;
  rig.sp.orient_point[2] = 10.f;
  std::vector<float> x, y, z;
  plane_grid(static_cast<int>(0.3f / h + 0.5f), h, x, y, z);
  rig.load(x, y, z);
  for (std::size_t k = 0; k < rig.b.n; ++k) rig.b.vz[k] = f(rig.b.sx[k], rig.b.sy[k]);
  rig.be->normals(rig.tree, rig.sp, rig.b);
  rig.be->frames(rig.tree, rig.sp, rig.b);
  rig.be->descriptors(rig.tree, rig.sp, rig.b);
  const std::size_t k = rig.slot(x.size() / 2);
  const std::size_t gg = static_cast<std::size_t>(grid * grid);
  if (t1_out) *t1_out = sf_v3(rig.b.t1x[k], rig.b.t1y[k], rig.b.t1z[k]);
  return std::vector<float>(rig.b.desc.begin() + k * gg, rig.b.desc.begin() + (k + 1) * gg);
}

TEST(ReferenceStages, DescriptorOfAConstantFieldIsConstant) {
  for (Interpolation it : {Interpolation::NormalizedGaussian, Interpolation::RbfSolve}) {
    const auto d = descriptor_of([](float, float) { return 0.01f; }, it, nullptr, 4,
                                 it == Interpolation::RbfSolve ? 0.075f : 0.025f);
    for (float v : d)
      // Shepard reproduces constants exactly (to rounding); the ridge solve to ~ridge.
      EXPECT_NEAR(v, 0.01f, it == Interpolation::RbfSolve ? 5e-4f : 1e-8f);
  }
}

TEST(ReferenceStages, DescriptorOfALinearFieldFollowsTheField) {
  // f = 0.1 x: the grid is symmetric under the point reflection through the centre, so the
  // Shepard descriptor is exactly antisymmetric; node values grow with x and ignore y; the RBF
  // solve interpolates the field itself at nodes inside the ball.
  const auto f = [](float x, float) { return 0.1f * x; };
  // The quadrant stds tie up to rounding, so either frame may come out: values follow t1.x.
  sf_vec3 t1, t1e;
  const auto d = descriptor_of(f, Interpolation::NormalizedGaussian, &t1);
  const int g = 4;
  const float r = 0.3f, spacing = 2.f * r / g;
  for (int j = 0; j < g; ++j)
    for (int i = 0; i < g; ++i) {
      EXPECT_NEAR(d[SF_NODE(i, j, g)], -d[SF_NODE(g - 1 - i, g - 1 - j, g)], 1e-7f);
      EXPECT_NEAR(d[SF_NODE(i, j, g)], d[SF_NODE(i, g - 1 - j, g)], 1e-7f);
      if (i > 0) {
        EXPECT_GT(d[SF_NODE(i, j, g)] * t1.x, d[SF_NODE(i - 1, j, g)] * t1.x);
      }
    }
  // Ridge solve over the whole ball: a coarser grid so that the ball holds <= 64 samples.
  const auto e = descriptor_of(f, Interpolation::RbfSolve, &t1e, 4, 0.075f);
  ASSERT_EQ(std::fabs(t1e.x), 1.f);
  for (int j = 1; j < g - 1; ++j)
    for (int i = 0; i < g; ++i) {
      const float xi = -r + (i + 0.5f) * spacing;
      // Inner rows lie within the ball's samples: the ridge solve is within 5% of the range.
      EXPECT_NEAR(e[SF_NODE(i, j, g)], f(xi * t1e.x, 0.f), 0.05f * 0.1f * r) << i << "," << j;
    }
}

TEST(ReferenceStages, OrientationRuleRotatesDescriptorAndFrame) {
  // A bump in the (+x, +y) quadrant keeps the frame; the mirrored bump in (-x, -y) flips it,
  // and the flipped descriptor equals the first one (the same shape seen in the turned frame).
  const auto bump = [](float sx, float sy) {
    return [sx, sy](float x, float y) {
      const float a = sx * x, b = sy * y;
      return a > 0.f && b > 0.f ? 0.5f * a * b : 0.f;
    };
  };
  for (int grid : {3, 4}) {
    sf_vec3 t_keep, t_flip;
    const auto keep =
        descriptor_of(bump(1.f, 1.f), Interpolation::NormalizedGaussian, &t_keep, grid);
    const auto flip =
        descriptor_of(bump(-1.f, -1.f), Interpolation::NormalizedGaussian, &t_flip, grid);
    EXPECT_EQ(t_keep.x, 1.f) << grid;
    EXPECT_EQ(t_flip.x, -1.f) << grid;
    for (std::size_t i = 0; i < keep.size(); ++i) EXPECT_NEAR(keep[i], flip[i], 1e-7f) << grid;
    EXPECT_GT(keep[SF_NODE(grid - 1, grid - 1, grid)], keep[0]);
  }
}

// Points in one cell with hand-set descriptors, frames and heights, for the similarity stage.
TEST(ReferenceStages, WeightsOfIdenticalAndOppositeDescriptors) {
  Rig rig;
  rig.sp.radius = 1.f;
  rig.sp.grid = 2;
  rig.sp.sigma = 0.02f;
  rig.sp.search = 1;
  std::vector<float> x = {0.1f, 0.2f, 0.3f, 0.25f, 0.15f}, y = {0.1f, 0.1f, 0.2f, 0.3f, 0.35f},
                     z(5, 0.f);
  rig.load(x, y, z);
  Buffers& b = rig.b;
  const float P[4] = {0.01f, -0.02f, 0.005f, 0.03f};
  // Points 0, 1, 2 share P; points 3, 4 have -P.
  for (std::size_t i = 0; i < 5; ++i) {
    const std::size_t k = rig.slot(i);
    for (int c = 0; c < 4; ++c) b.desc[k * 4 + c] = i < 3 ? P[c] : -P[c];
    b.nx[k] = 0.f, b.ny[k] = 0.f, b.nz[k] = 1.f;
    b.t1x[k] = 1.f, b.t1y[k] = 0.f, b.t1z[k] = 0.f;
    b.vz[k] = 0.001f * static_cast<float>(i + 1);  // heights 1..5 mm along n
    b.vx[k] = 0.f, b.vy[k] = 0.f;
  }
  rig.be->similarity(rig.tree, rig.sp, b);
  // d2 between P and -P = sum (2 P_c)^2 / G^2.
  double d2 = 0.0;
  for (float c : P) d2 += 4.0 * c * c;
  d2 /= 4.0;
  const double w_opp = std::exp(-d2 / (0.02 * 0.02));
  for (std::size_t i = 0; i < 5; ++i) {
    const std::size_t k = rig.slot(i);
    const bool first = i < 3;
    // Same-descriptor points weigh exactly 1; opposite ones w_opp.
    const double wsum = first ? 3.0 + 2.0 * w_opp : 2.0 + 3.0 * w_opp;
    const double hs = first ? (1 + 2 + 3) * 0.001 + (4 + 5) * 0.001 * w_opp
                            : (4 + 5) * 0.001 + (1 + 2 + 3) * 0.001 * w_opp;
    EXPECT_EQ(b.ncand[k], 5u);
    EXPECT_NEAR(b.wsum[k], wsum, 1e-6 * wsum);
    EXPECT_NEAR(b.oz[k], hs / wsum, 1e-8);
    EXPECT_NEAR(b.ox[k], x[i], 1e-7);
    EXPECT_NEAR(b.oy[k], y[i], 1e-7);
  }
  EXPECT_GT(w_opp, 0.01);  // the configuration actually tests a weight strictly inside (0, 1)
  EXPECT_LT(w_opp, 0.9);
}

// self_weight > 0 (non-local means' self weight): each point's own weight is self_weight x the
// largest weight among its other candidates instead of exp(0) = 1, and it is 1 when every other
// weight is 0. Six points in one cell with distinct descriptors c_i P and heights 1..6 mm.
TEST(ReferenceStages, SelfWeightIsTheLargestOtherWeight) {
  const std::vector<float> x = {0.1f, 0.2f, 0.3f, 0.25f, 0.15f, 0.35f},
                           y = {0.1f, 0.1f, 0.2f, 0.3f, 0.35f, 0.15f}, z(6, 0.f);
  const float c[6] = {1.0f, 1.3f, -0.4f, 0.2f, 2.0f, -1.1f};
  const float P[4] = {0.01f, -0.02f, 0.005f, 0.03f};
  for (const float self : {1.0f, 0.5f}) {
    SCOPED_TRACE("self_weight " + std::to_string(self));
    Rig rig;
    rig.sp.radius = 1.f;
    rig.sp.grid = 2;
    rig.sp.sigma = 0.02f;
    rig.sp.search = 1;
    rig.sp.self_weight = self;
    rig.load(x, y, z);
    Buffers& b = rig.b;
    for (std::size_t i = 0; i < 6; ++i) {
      const std::size_t k = rig.slot(i);
      for (int a = 0; a < 4; ++a) b.desc[k * 4 + a] = c[i] * P[a];
      b.nx[k] = 0.f, b.ny[k] = 0.f, b.nz[k] = 1.f;
      b.t1x[k] = 1.f, b.t1y[k] = 0.f, b.t1z[k] = 0.f;
      b.vx[k] = 0.f, b.vy[k] = 0.f, b.vz[k] = 0.001f * static_cast<float>(i + 1);
    }
    rig.be->similarity(rig.tree, rig.sp, b);
    double p2 = 0.0;  // |P|^2
    for (float a : P) p2 += static_cast<double>(a) * a;
    for (std::size_t i = 0; i < 6; ++i) {
      double wmax = 0.0, ws = 0.0, hs = 0.0;
      for (std::size_t j = 0; j < 6; ++j) {
        if (j == i) continue;
        const double dc = static_cast<double>(c[i]) - c[j];
        const double w = std::exp(-(dc * dc * p2 / 4.0) / (0.02 * 0.02));
        wmax = std::max(wmax, w);
        ws += w;
        hs += w * 0.001 * static_cast<double>(j + 1);
      }
      ws += self * wmax;
      hs += self * wmax * 0.001 * static_cast<double>(i + 1);
      const std::size_t k = rig.slot(i);
      EXPECT_EQ(b.ncand[k], 6u) << "point " << i;
      EXPECT_NEAR(b.wsum[k], ws, 1e-5 * ws) << "point " << i;
      EXPECT_NEAR(b.oz[k], hs / ws, 1e-8) << "point " << i;
      EXPECT_LT(wmax, 0.95) << "point " << i;  // the own weight is really below exp(0) = 1
    }
  }
  // Every other weight underflows to 0: the own weight is 1 and the point keeps its height.
  Rig rig;
  rig.sp.radius = 1.f;
  rig.sp.grid = 2;
  rig.sp.sigma = 1e-6f;
  rig.sp.self_weight = 1.f;
  rig.load(x, y, z);
  for (std::size_t i = 0; i < 6; ++i) {
    const std::size_t k = rig.slot(i);
    for (int a = 0; a < 4; ++a) rig.b.desc[k * 4 + a] = c[i] * P[a];
    rig.b.nx[k] = 0.f, rig.b.ny[k] = 0.f, rig.b.nz[k] = 1.f;
    rig.b.t1x[k] = 1.f, rig.b.t1y[k] = 0.f, rig.b.t1z[k] = 0.f;
    rig.b.vx[k] = 0.f, rig.b.vy[k] = 0.f, rig.b.vz[k] = 0.001f * static_cast<float>(i + 1);
  }
  rig.be->similarity(rig.tree, rig.sp, rig.b);
  for (std::size_t i = 0; i < 6; ++i) {
    const std::size_t k = rig.slot(i);
    EXPECT_EQ(rig.b.wsum[k], 1.f) << "point " << i;
    EXPECT_NEAR(rig.b.oz[k], 0.001 * static_cast<double>(i + 1), 1e-9) << "point " << i;
  }
}

TEST(ReferenceStages, HeightsAreAveragedAsLocalCoordinates) {
  // Two points with identical descriptors and opposite frames (t1 = +x and -x). Heights are
  // averaged in local coordinates (paper section 6): point 0's height +4 mm along its t1 is
  // +4 mm along point 1's t1 too, i.e. along world -x for point 1.
  Rig rig;
  rig.sp.radius = 1.f;
  rig.sp.grid = 2;
  rig.sp.sigma = 1.f;
  std::vector<float> x = {0.1f, 0.2f}, y = {0.1f, 0.1f}, z = {0.f, 0.f};
  rig.load(x, y, z);
  Buffers& b = rig.b;
  for (std::size_t i = 0; i < 2; ++i) {
    const std::size_t k = rig.slot(i);
    b.nz[k] = 1.f;
    b.t1x[k] = i == 0 ? 1.f : -1.f;
  }
  b.vx[rig.slot(0)] = 0.004f;  // world +x height on point 0, none on point 1
  b.vy[rig.slot(0)] = 0.002f;  // world +y = +t2 for point 0 (t2 = n x t1)
  rig.be->similarity(rig.tree, rig.sp, b);
  // Both get delta = (2 mm, 1 mm, 0) in their own frame.
  EXPECT_NEAR(b.ox[rig.slot(0)], 0.1f + 0.002f, 1e-8f);
  EXPECT_NEAR(b.oy[rig.slot(0)], 0.1f + 0.001f, 1e-8f);
  EXPECT_NEAR(b.ox[rig.slot(1)], 0.2f - 0.002f, 1e-8f);
  EXPECT_NEAR(b.oy[rig.slot(1)], 0.1f - 0.001f, 1e-8f);
}

TEST(ReferenceStages, BilateralStepMatchesTheFormula) {
  Rig rig;
  rig.sp.radius = 0.35f;
  rig.sp.sigma_d = 0.15f;
  rig.sp.sigma_n = 0.03f;
  std::vector<float> x, y, z;
  plane_grid(6, 0.1f, x, y, z);
  const std::size_t centre = x.size() / 2;
  const float hc = 0.05f;
  z[centre] = hc;
  rig.load(x, y, z);
  rig.be->bilateral_step(rig.tree, rig.sp, rig.b);
  // Normal of the ball is exactly z (symmetry); every plane neighbour has d_n = -hc.
  double sw = 1.0, swd = 0.0;  // self: w = 1, d_n = 0
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (i == centre) continue;
    const double dd2 = double(x[i]) * x[i] + double(y[i]) * y[i] + double(hc) * hc;
    if (dd2 > 0.35 * 0.35) continue;
    const double w =
        std::exp(-dd2 / (2 * 0.15 * 0.15)) * std::exp(-double(hc) * hc / (2 * 0.03 * 0.03));
    sw += w;
    swd += w * -hc;
  }
  EXPECT_NEAR(rig.b.oz[rig.slot(centre)], hc + swd / sw, 1e-7);
  EXPECT_LT(rig.b.oz[rig.slot(centre)], hc);
}

}  // namespace
