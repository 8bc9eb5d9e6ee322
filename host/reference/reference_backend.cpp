// reference_backend.cpp: the scalar single-threaded stages, written plainly as the oracle.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "common/sf_geom.h"
#include "common/sf_morton.h"
#include "pipeline/stages.hpp"
#include "simfilter/error.hpp"

namespace simfilter::pipeline {

namespace {

sf_vec3 at(const std::vector<float>& x, const std::vector<float>& y, const std::vector<float>& z,
           std::size_t k) {
  return sf_v3(x[k], y[k], z[k]);
}

void put(std::vector<float>& x, std::vector<float>& y, std::vector<float>& z, std::size_t k,
         sf_vec3 v) {
  x[k] = v.x;
  y[k] = v.y;
  z[k] = v.z;
}

// Plane fit of a ball around p: mean offset m = sum(w d) / sum(w) with d = q - p, covariance
// M = sum(w (d - m)(d - m)^T) / sum(w), eigen-decomposition of M. w[j] weighs member ball[j];
// w == nullptr: every weight 1 (then sum(w) is the ball count).
struct PlaneFit {
  sf_vec3 mean;
  sf_eig3 eig;
};

PlaneFit fit_plane(const Octree& tree, sf_vec3 p, const std::vector<std::uint32_t>& ball,
                   const float* w) {
  const auto& X = tree.sorted_x();
  const auto& Y = tree.sorted_y();
  const auto& Z = tree.sorted_z();
  sf_vec3 sum = sf_v3(0.f, 0.f, 0.f);
  float wsum = 0.f;
  for (std::size_t j = 0; j < ball.size(); ++j) {
    const std::uint32_t q = ball[j];
    const sf_vec3 d = sf_sub(sf_v3(X[q], Y[q], Z[q]), p);
    if (w) {
      sum = sf_add(sum, sf_scale(d, w[j]));
      wsum = wsum + w[j];
    } else {
      sum = sf_add(sum, d);
    }
  }
  if (!w) wsum = static_cast<float>(ball.size());
  const float inv = 1.0f / wsum;
  PlaneFit f;
  f.mean = sf_scale(sum, inv);
  sf_sym3 m = sf_sym3_zero();
  for (std::size_t j = 0; j < ball.size(); ++j) {
    const std::uint32_t q = ball[j];
    const sf_vec3 d = sf_sub(sf_sub(sf_v3(X[q], Y[q], Z[q]), p), f.mean);
    m = w ? sf_sym3_add_outer_w(m, d, w[j]) : sf_sym3_add_outer(m, d);
  }
  f.eig = sf_eig_sym3(sf_sym3_scale(m, inv));
  return f;
}

sf_vec3 frame_t2(sf_vec3 n, sf_vec3 t1) {
  return sf_cross(n, t1);
}

class ReferenceBackend final : public StageBackend {
 public:
  std::string name() const override { return "reference"; }

  void mcm_step(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    const auto& X = tree.sorted_x();
    const auto& Y = tree.sorted_y();
    const auto& Z = tree.sorted_z();
    std::vector<std::uint32_t> ball;
    std::vector<float> density, w;
    if (p.mcm_inverse_density) {  // 1 / |B(q)|, from a first pass over the cloud
      density.resize(n);
      for (std::size_t k = 0; k < n; ++k) {
        ball.clear();
        tree.ball(X[k], Y[k], Z[k], p.radius, ball);
        density[k] = 1.0f / static_cast<float>(ball.size());
      }
    }
    const float r2 = p.radius * p.radius;
    const float inv_shell = sf_taper_inv_shell(p.radius, p.mcm_taper);
    const bool weighted = p.mcm_inverse_density || inv_shell > 0.f;
    for (std::size_t k = 0; k < n; ++k) {
      const sf_vec3 pk = sf_v3(X[k], Y[k], Z[k]);
      ball.clear();
      tree.ball(pk.x, pk.y, pk.z, p.radius, ball);
      if (ball.size() < SF_MIN_BALL) {
        put(b.sx, b.sy, b.sz, k, pk);
        b.flags[k] |= SF_FLAG_ISOLATED_MCM;
        continue;
      }
      if (weighted) {  // w = taper(|q - p|^2) * density(q), each factor 1 when off
        w.resize(ball.size());
        for (std::size_t j = 0; j < ball.size(); ++j) {
          const std::uint32_t q = ball[j];
          w[j] = inv_shell > 0.f
                     ? sf_taper_weight(sf_dist2(pk.x, pk.y, pk.z, X[q], Y[q], Z[q]), r2, inv_shell)
                     : 1.0f;
          if (p.mcm_inverse_density) w[j] = w[j] * density[q];
        }
      }
      const PlaneFit f = fit_plane(tree, pk, ball, weighted ? w.data() : nullptr);
      const sf_vec3 nrm = f.eig.vec[0];
      put(b.sx, b.sy, b.sz, k, sf_add(pk, sf_scale(nrm, sf_dot(f.mean, nrm))));
    }
  }

  void normals(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    const sf_vec3 point = sf_v3(p.orient_point[0], p.orient_point[1], p.orient_point[2]);
    std::vector<std::uint32_t> ball;
    for (std::size_t k = 0; k < n; ++k) {
      const sf_vec3 s = at(b.sx, b.sy, b.sz, k);
      ball.clear();
      tree.ball(s.x, s.y, s.z, p.radius, ball);
      if (ball.size() < SF_MIN_BALL) {
        put(b.nx, b.ny, b.nz, k, sf_v3(0.f, 0.f, 1.f));
        b.flags[k] |= SF_FLAG_ISOLATED;
        continue;
      }
      sf_vec3 nrm = fit_plane(tree, s, ball, nullptr).eig.vec[0];
      sf_vec3 ref;
      if (p.orientation == NormalOrientation::TowardsViewpoint)
        ref = sf_sub(point, s);
      else if (p.orientation == NormalOrientation::InputNormals)
        ref = at(b.inx, b.iny, b.inz, k);
      else
        ref = sf_sub(s, point);
      if (sf_dot(nrm, ref) < 0.f) nrm = sf_scale(nrm, -1.f);
      put(b.nx, b.ny, b.nz, k, nrm);
    }
  }

  void frames(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    std::vector<std::uint32_t> ball;
    for (std::size_t k = 0; k < n; ++k) {
      const sf_vec3 nk = at(b.nx, b.ny, b.nz, k);
      if (b.flags[k] & SF_FLAG_ISOLATED) {
        put(b.t1x, b.t1y, b.t1z, k, sf_fallback_tangent(nk));
        continue;
      }
      const sf_vec3 s = at(b.sx, b.sy, b.sz, k);
      ball.clear();
      tree.ball(s.x, s.y, s.z, p.radius, ball);
      // Neighbour normals flipped to agree with n(p); centred covariance in two passes.
      sf_vec3 sum = sf_v3(0.f, 0.f, 0.f);
      float cnt = 0.f;
      for (std::uint32_t q : ball) {
        if (b.flags[q] & SF_FLAG_ISOLATED) continue;
        sf_vec3 nq = at(b.nx, b.ny, b.nz, q);
        if (sf_dot(nq, nk) < 0.f) nq = sf_scale(nq, -1.f);
        sum = sf_add(sum, nq);
        cnt = cnt + 1.f;
      }
      const float inv = 1.0f / cnt;
      const sf_vec3 mean = sf_scale(sum, inv);
      sf_sym3 c = sf_sym3_zero();
      for (std::uint32_t q : ball) {
        if (b.flags[q] & SF_FLAG_ISOLATED) continue;
        sf_vec3 nq = at(b.nx, b.ny, b.nz, q);
        if (sf_dot(nq, nk) < 0.f) nq = sf_scale(nq, -1.f);
        c = sf_sym3_add_outer(c, sf_sub(nq, mean));
      }
      const sf_eig3 e = sf_eig_sym3(sf_sym3_scale(c, inv));
      const sf_vec3 e1 = e.vec[2];
      const sf_vec3 proj = sf_sub(e1, sf_scale(nk, sf_dot(e1, nk)));
      if (e.val[2] - e.val[1] < p.frame_gap || sf_norm(proj) < 1e-3f) {
        put(b.t1x, b.t1y, b.t1z, k, sf_fallback_tangent(nk));
        b.flags[k] |= SF_FLAG_DEGENERATE;
      } else {
        put(b.t1x, b.t1y, b.t1z, k, sf_normalize(proj));
      }
    }
  }

  void descriptors(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    const int g = p.grid;
    const std::size_t gg = static_cast<std::size_t>(g) * static_cast<std::size_t>(g);
    const float r = p.radius;
    const float spacing = 2.0f * r / static_cast<float>(g);
    const float width = p.rbf_width * spacing;
    const float inv2s2 = 1.0f / (2.0f * width * width);
    std::vector<float> node(static_cast<std::size_t>(g));
    for (int i = 0; i < g; ++i) node[i] = -r + (static_cast<float>(i) + 0.5f) * spacing;
    std::vector<std::uint32_t> ball;
    std::vector<float> sa, sb, sh, sd2;
    std::vector<std::uint32_t> order;
    std::vector<float> kmat, coef;
    for (std::size_t k = 0; k < n; ++k) {
      float* d = &b.desc[k * gg];
      std::fill(d, d + gg, 0.f);
      if (b.flags[k] & SF_FLAG_ISOLATED) continue;
      const sf_vec3 s = at(b.sx, b.sy, b.sz, k);
      const sf_vec3 nk = at(b.nx, b.ny, b.nz, k);
      sf_vec3 t1 = at(b.t1x, b.t1y, b.t1z, k);
      const sf_vec3 t2 = frame_t2(nk, t1);
      ball.clear();
      tree.ball(s.x, s.y, s.z, r, ball);
      sa.clear();
      sb.clear();
      sh.clear();
      sd2.clear();
      for (std::uint32_t q : ball) {
        const sf_vec3 dq = sf_sub(at(b.sx, b.sy, b.sz, q), s);
        sa.push_back(sf_dot(dq, t1));
        sb.push_back(sf_dot(dq, t2));
        if (p.descriptor_value == DescriptorValue::HeightOfV)
          sh.push_back(sf_dot(at(b.vx, b.vy, b.vz, q), nk));
        else
          sh.push_back(sf_dot(sf_sub(at(b.px, b.py, b.pz, q), s), nk));
        sd2.push_back(sf_dist2(b.sx[q], b.sy[q], b.sz[q], s.x, s.y, s.z));
      }
      bool solved = false;
      if (p.interpolation == Interpolation::RbfSolve)
        solved = rbf_solve(p, node, inv2s2, sa, sb, sh, sd2, order, kmat, coef, d);
      if (!solved) shepard(g, node, inv2s2, sa, sb, sh, d);
      if (sf_orientation_flip(d, g)) {
        sf_rotate180(d, g);
        put(b.t1x, b.t1y, b.t1z, k, sf_scale(t1, -1.f));
      }
    }
  }

  void similarity(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    const std::size_t gg = static_cast<std::size_t>(p.grid) * static_cast<std::size_t>(p.grid);
    const float inv_gg = 1.0f / static_cast<float>(gg);
    const float inv_s2 = 1.0f / (p.sigma * p.sigma);
    // Each point's height in its own frame, v(q) = (<V,t1>, <V,t2>, <V,n>).
    std::vector<float> lx(n), ly(n), lz(n);
    for (std::size_t q = 0; q < n; ++q) {
      const sf_vec3 v = at(b.vx, b.vy, b.vz, q);
      const sf_vec3 nq = at(b.nx, b.ny, b.nz, q);
      const sf_vec3 t1 = at(b.t1x, b.t1y, b.t1z, q);
      lx[q] = sf_dot(v, t1);
      ly[q] = sf_dot(v, frame_t2(nq, t1));
      lz[q] = sf_dot(v, nq);
    }
    std::vector<std::uint32_t> cand;
    for (std::size_t k = 0; k < n; ++k) {
      if (b.flags[k] & SF_FLAG_ISOLATED) {
        put(b.ox, b.oy, b.oz, k, at(b.px, b.py, b.pz, k));
        b.wsum[k] = 0.f;
        b.ncand[k] = 0;
        continue;
      }
      const sf_vec3 s = at(b.sx, b.sy, b.sz, k);
      cand.clear();
      tree.candidates(s.x, s.y, s.z, p.search, cand);
      const float* dk = &b.desc[k * gg];
      float sw = 0.f, sx = 0.f, sy = 0.f, sz = 0.f;
      float wmax = 0.f;  // largest weight of the other candidates (self_weight > 0)
      std::uint32_t count = 0;
      for (std::uint32_t q : cand) {
        if (b.flags[q] & SF_FLAG_ISOLATED) continue;
        const float* dq = &b.desc[q * gg];
        float d2 = 0.f;
        for (std::size_t i = 0; i < gg; ++i) {
          const float t = dk[i] - dq[i];
          d2 = d2 + t * t;
        }
        d2 = d2 * inv_gg;
        const float w = SF_EXP(-(d2 * inv_s2));
        if (p.self_weight > 0.f) {
          if (q == k) continue;  // added after the walk, once its weight is known
          wmax = w > wmax ? w : wmax;
        }
        sw = sw + w;
        sx = sx + w * lx[q];
        sy = sy + w * ly[q];
        sz = sz + w * lz[q];
        ++count;
      }
      if (p.self_weight > 0.f) {
        // Non-local means' self weight: as large as the best other match, not exp(0) = 1.
        const float w = wmax > 0.f ? p.self_weight * wmax : 1.f;
        sw = sw + w;
        sx = sx + w * lx[k];
        sy = sy + w * ly[k];
        sz = sz + w * lz[k];
        ++count;
      }
      const float dx = sx / sw, dy = sy / sw, dz = sz / sw;
      const sf_vec3 nk = at(b.nx, b.ny, b.nz, k);
      const sf_vec3 t1 = at(b.t1x, b.t1y, b.t1z, k);
      const sf_vec3 t2 = frame_t2(nk, t1);
      b.ox[k] = s.x + (dx * t1.x + dy * t2.x + dz * nk.x);
      b.oy[k] = s.y + (dx * t1.y + dy * t2.y + dz * nk.y);
      b.oz[k] = s.z + (dx * t1.z + dy * t2.z + dz * nk.z);
      b.wsum[k] = sw;
      b.ncand[k] = count;
    }
  }

  void bilateral_step(const Octree& tree, const StageParams& p, Buffers& b) override {
    const std::size_t n = tree.num_points();
    const auto& X = tree.sorted_x();
    const auto& Y = tree.sorted_y();
    const auto& Z = tree.sorted_z();
    const float inv2d = 1.0f / (2.0f * p.sigma_d * p.sigma_d);
    const float inv2n = 1.0f / (2.0f * p.sigma_n * p.sigma_n);
    if (p.sides && (b.inx.size() < n || b.iny.size() < n || b.inz.size() < n))
      throw ComputeError("bilateral: separate sides without input normals");
    std::vector<std::uint32_t> ball;
    for (std::size_t k = 0; k < n; ++k) {
      const sf_vec3 pk = sf_v3(X[k], Y[k], Z[k]);
      ball.clear();
      tree.ball(pk.x, pk.y, pk.z, p.radius, ball);
      if (ball.size() < SF_MIN_BALL) {
        put(b.ox, b.oy, b.oz, k, pk);
        b.flags[k] |= SF_FLAG_BILATERAL;
        continue;
      }
      const sf_vec3 nrm = fit_plane(tree, pk, ball, nullptr).eig.vec[0];
      // Sums over the whole ball, and over the point's own side (sides: itself and the q whose
      // input normal agrees with its own), in ball order.
      float sw = 0.f, swd = 0.f, tw = 0.f, twd = 0.f;
      std::uint32_t agree = 0;
      const sf_vec3 side = p.sides ? at(b.inx, b.iny, b.inz, k) : sf_v3(0.f, 0.f, 0.f);
      for (std::uint32_t q : ball) {
        const sf_vec3 d = sf_sub(sf_v3(X[q], Y[q], Z[q]), pk);
        const float dd2 = sf_dot(d, d);
        const float dn = sf_dot(nrm, d);
        const float w = SF_EXP(-(dd2 * inv2d)) * SF_EXP(-(dn * dn * inv2n));
        sw = sw + w;
        swd = swd + w * dn;
        if (!p.sides) continue;
        const bool same = q != k && sf_dot(side, at(b.inx, b.iny, b.inz, q)) > 0.f;
        agree += same ? 1u : 0u;
        if (same || q == k) {
          tw = tw + w;
          twd = twd + w * dn;
        }
      }
      const bool trusted =
          p.sides && SF_SIDE_TRUST * agree >= static_cast<std::uint32_t>(ball.size()) - 1u;
      put(b.ox, b.oy, b.oz, k, sf_add(pk, sf_scale(nrm, trusted ? twd / tw : swd / sw)));
    }
  }

 private:
  // Normalised Gaussian (Shepard) interpolation: node = sum(w h) / sum(w), nodes j-major.
  static void shepard(int g, const std::vector<float>& node, float inv2s2,
                      const std::vector<float>& sa, const std::vector<float>& sb,
                      const std::vector<float>& sh, float* d) {
    for (int j = 0; j < g; ++j)
      for (int i = 0; i < g; ++i) {
        float sw = 0.f, swh = 0.f;
        for (std::size_t q = 0; q < sa.size(); ++q) {
          const float da = sa[q] - node[i];
          const float db = sb[q] - node[j];
          const float w = SF_EXP(-((da * da + db * db) * inv2s2));
          sw = sw + w;
          swh = swh + w * sh[q];
        }
        d[SF_NODE(i, j, g)] = sw > 0.f ? swh / sw : 0.f;
      }
  }

  // Gaussian RBF solve with a ridge on the rbf_samples samples nearest to p_S (ties: canonical
  // order). Returns false if the system is not positive definite.
  static bool rbf_solve(const StageParams& p, const std::vector<float>& node, float inv2s2,
                        const std::vector<float>& sa, const std::vector<float>& sb,
                        const std::vector<float>& sh, const std::vector<float>& sd2,
                        std::vector<std::uint32_t>& order, std::vector<float>& kmat,
                        std::vector<float>& coef, float* d) {
    const int g = p.grid;
    order.resize(sa.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::uint32_t a, std::uint32_t c) { return sd2[a] < sd2[c]; });
    const int m = static_cast<int>(std::min<std::size_t>(order.size(), p.rbf_samples));
    kmat.assign(static_cast<std::size_t>(m) * m, 0.f);
    coef.resize(m);
    for (int i = 0; i < m; ++i) {
      const std::uint32_t qi = order[i];
      coef[i] = sh[qi];
      for (int j = 0; j < m; ++j) {
        const std::uint32_t qj = order[j];
        const float da = sa[qi] - sa[qj];
        const float db = sb[qi] - sb[qj];
        float v = SF_EXP(-((da * da + db * db) * inv2s2));
        if (i == j) v = v + p.rbf_ridge;
        kmat[static_cast<std::size_t>(i) * m + j] = v;
      }
    }
    if (!sf_cholesky_solve(kmat.data(), coef.data(), m)) return false;
    for (int j = 0; j < g; ++j)
      for (int i = 0; i < g; ++i) {
        float v = 0.f;
        for (int q = 0; q < m; ++q) {
          const std::uint32_t qq = order[q];
          const float da = sa[qq] - node[i];
          const float db = sb[qq] - node[j];
          v = v + coef[q] * SF_EXP(-((da * da + db * db) * inv2s2));
        }
        d[SF_NODE(i, j, g)] = v;
      }
    return true;
  }
};

}  // namespace

std::unique_ptr<StageBackend> make_reference_backend() {
  return std::make_unique<ReferenceBackend>();
}

}  // namespace simfilter::pipeline
