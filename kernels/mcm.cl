/* mcm.cl: one mean-curvature-motion step: each point projected on the regression plane of its
 * ball (ALGORITHM.md section 2), and the ball counts used by the inverse-density weights. */
#pragma OPENCL FP_CONTRACT OFF
#include "common/sf_block.h"
#include "common/sf_geom.h"
#include "common/sf_morton.h"

#ifndef WG_SIZE
#define WG_SIZE 64
#endif

/* One work-item per point of [first, first + count) in sorted order. Neighbour slot s is read
 * at s - base (the window of the batch). Output index i - first. */
/* Inverse-density weight 1 / |B(p)| of every point, for the weighted MCM variant. */
__kernel void ball_weights(uint first, uint count, uint base, __global const float* px,
                           __global const float* py, __global const float* pz, SF_TREE_ARGS,
                           float r, __global float* out_w) {
  uint g = get_global_id(0);
  if (g >= count) return;
  const float r2 = r * r; /* as the host computes it */
  uint i = first + g;
  float x = px[i - base], y = py[i - base], z = pz[i - base];
  sf_cells cl;
  sf_ball_cells(x, y, z, r, SF_TREE_PASS, &cl);
  uint k = 0;
  SF_FOR_CELL_LIST(cl, s0, s1) {
    for (uint s = s0; s < s1; ++s)
      if (sf_dist2(x, y, z, px[s - base], py[s - base], pz[s - base]) <= r2) ++k;
  }
  out_w[g] = 1.0f / (float)k;
}

/* The weight of member q in p's MCM sums: the ball-boundary taper (sf_taper_weight, when
 * inv_shell > 0) times the inverse-density weight ball_w (when weighted != 0), 1 without both. */
inline float sf_mcm_weight(float x, float y, float z, sf_vec3 q, float r2, float inv_shell,
                           int weighted, __global const float* ball_w, uint ls) {
  float w = 1.0f;
  if (inv_shell > 0.0f) w = sf_taper_weight(sf_dist2(x, y, z, q.x, q.y, q.z), r2, inv_shell);
  if (weighted) w = w * ball_w[ls];
  return w;
}

/* First half of an MCM step: the ball's centroid offset m and covariance M (both divided by the
 * ball's weight) per point, into mom[j * count + g] for j = 0..8 (m.x, m.y, m.z, M.a00, a01,
 * a02, a11, a12, a22), and iso[g] = 1 where the ball holds fewer than SF_MIN_BALL points (the
 * point is then not moved and flagged). ball_w: the weights of ball_weights, read only when
 * weighted != 0 (any buffer otherwise); inv_shell > 0: the ball-boundary taper multiplies every
 * member's weight (sf_mcm_weight). */
__kernel void mcm_moments(uint first, uint count, uint base, __global const float* px,
                          __global const float* py, __global const float* pz, SF_TREE_ARGS, float r,
                          int weighted, __global const float* ball_w, float inv_shell,
                          __global float* mom, __global uchar* iso, __global uchar* flags) {
  uint g = get_global_id(0);
  if (g >= count) return;
  const float r2 = r * r; /* as the host computes it */
  uint i = first + g;
  float x = px[i - base], y = py[i - base], z = pz[i - base];
  sf_vec3 p = sf_v3(x, y, z);
  sf_cells cl;
  sf_ball_cells(x, y, z, r, SF_TREE_PASS, &cl);
  uint ball[SF_BALL_CACHE];
  uint k = sf_ball_collect(x, y, z, &cl, px, py, pz, base, r2, 0, 0, ball);
  if (k < SF_MIN_BALL) {
    for (int j = 0; j < 9; ++j) mom[(size_t)j * count + g] = 0.0f;
    iso[g] = (uchar)1;
    flags[g] = (uchar)(flags[g] | SF_FLAG_ISOLATED_MCM);
    return;
  }
  iso[g] = (uchar)0;
  const int cached = k < SF_BALL_CACHE;
  const int use_w = weighted || inv_shell > 0.0f;
  float wsum = 0.0f;
  sf_vec3 sum = sf_v3(0.0f, 0.0f, 0.0f);
  if (cached) { /* the collected members, in canonical order */
    for (uint j = 0; j < k; ++j) {
      uint ls = ball[j];
      sf_vec3 q = sf_v3(px[ls], py[ls], pz[ls]);
      sf_vec3 d = sf_sub(q, p);
      if (use_w) {
        float w = sf_mcm_weight(x, y, z, q, r2, inv_shell, weighted, ball_w, ls);
        wsum = wsum + w;
        sum = sf_add(sum, sf_scale(d, w));
      } else {
        sum = sf_add(sum, d);
      }
    }
  } else { /* a ball larger than the cache: scan the cells again */
    SF_FOR_CELL_LIST(cl, s0, s1) {
      for (uint s = s0; s < s1; ++s) {
        sf_vec3 q = sf_v3(px[s - base], py[s - base], pz[s - base]);
        if (sf_dist2(x, y, z, q.x, q.y, q.z) <= r2) {
          sf_vec3 d = sf_sub(q, p);
          if (use_w) {
            float w = sf_mcm_weight(x, y, z, q, r2, inv_shell, weighted, ball_w, s - base);
            wsum = wsum + w;
            sum = sf_add(sum, sf_scale(d, w));
          } else {
            sum = sf_add(sum, d);
          }
        }
      }
    }
  }
  float inv = use_w ? 1.0f / wsum : 1.0f / (float)k;
  sf_vec3 m = sf_scale(sum, inv);
  sf_sym3 M = sf_sym3_zero();
  if (cached) {
    for (uint j = 0; j < k; ++j) {
      uint ls = ball[j];
      sf_vec3 q = sf_v3(px[ls], py[ls], pz[ls]);
      sf_vec3 e = sf_sub(sf_sub(q, p), m);
      if (use_w)
        M = sf_sym3_add_outer_w(M, e,
                                sf_mcm_weight(x, y, z, q, r2, inv_shell, weighted, ball_w, ls));
      else
        M = sf_sym3_add_outer(M, e);
    }
  } else {
    SF_FOR_CELL_LIST(cl, s0, s1) {
      for (uint s = s0; s < s1; ++s) {
        sf_vec3 q = sf_v3(px[s - base], py[s - base], pz[s - base]);
        if (sf_dist2(x, y, z, q.x, q.y, q.z) <= r2) {
          sf_vec3 e = sf_sub(sf_sub(q, p), m);
          if (use_w)
            M = sf_sym3_add_outer_w(
                M, e, sf_mcm_weight(x, y, z, q, r2, inv_shell, weighted, ball_w, s - base));
          else
            M = sf_sym3_add_outer(M, e);
        }
      }
    }
  }
  M = sf_sym3_scale(M, inv);
  mom[g] = m.x;
  mom[(size_t)count + g] = m.y;
  mom[(size_t)2 * count + g] = m.z;
  sf_store_sym3(mom + (size_t)3 * count, count, g, M);
}

/* mcm_moments for the unweighted, untapered step (the default), a tile of up to 16 points of one
 * cell per work-item on float16 lanes (sf_tile_ball_sums: the same bits as mcm_moments). tiles:
 * three entries per tile, the batch index of its first point (its points are consecutive), its
 * point count and its cell-table index. Points at window slot g + off (off = first - base). */
__kernel void mcm_moments_tiles(uint count, uint ntiles, __global const uint* tiles, uint off,
                                uint base, __global const float* px, __global const float* py,
                                __global const float* pz, SF_TREE_ARGS, float r,
                                __global float* mom, __global uchar* iso, __global uchar* flags) {
  uint t = get_global_id(0);
  if (t >= ntiles) return;
  const float r2 = r * r; /* as the host computes it */
  uint g0, n, home, ls[SF_TILE];
  sf_tile_slots(tiles, t, off, &g0, &n, &home, ls);
  const sf_tile tl = sf_tile_load(ls, n, r, px, py, pz, grid_min_x, grid_min_y, grid_min_z,
                                  grid_inv_cell, grid_dim);
  sf_tile_sums b =
      sf_tile_ball_sums(tl, home, r2, px, py, pz, base, cell_start, cell_count, cell_nbr);
  int k[SF_TILE];
  float o[9][SF_TILE];
  vstore16(b.k, 0, k);
  vstore16(b.mx, 0, o[0]);
  vstore16(b.my, 0, o[1]);
  vstore16(b.mz, 0, o[2]);
  sf_tile_store_cov(&b, &o[3][0]);
  for (uint l = 0; l < n; ++l) {
    const uint g = g0 + l;
    const int isolated = (uint)k[l] < SF_MIN_BALL;
    for (int j = 0; j < 9; ++j) mom[(size_t)j * count + g] = isolated ? 0.0f : o[j][l];
    iso[g] = (uchar)isolated;
    if (isolated) flags[g] = (uchar)(flags[g] | SF_FLAG_ISOLATED_MCM);
  }
}

/* Second half: each point moved along the smallest eigenvector n of M by <m, n> (its projection
 * on the regression plane), or kept where iso != 0. One work-item per 16 points: the eigen
 * solver runs on float16 lanes (sf_eig_sym3_raw_f16, the scalar operations lane by lane), the
 * last partial group point by point. Positions are read at px[off + j] (off = first - base). */
__kernel void mcm_project(uint count, uint off, __global const float* px, __global const float* py,
                          __global const float* pz, __global const float* mom,
                          __global const uchar* iso, __global float* sx, __global float* sy,
                          __global float* sz) {
  uint i0 = get_global_id(0) * 16u;
  if (i0 >= count) return;
  if (i0 + 16u <= count) {
    float16 x = vload16(0, px + off + i0), y = vload16(0, py + off + i0),
            z = vload16(0, pz + off + i0);
    float16 mx = vload16(0, mom + i0), my = vload16(0, mom + count + i0),
            mz = vload16(0, mom + (size_t)2 * count + i0);
    float16 o[12];
    sf_eig_sym3_raw_f16(
        vload16(0, mom + (size_t)3 * count + i0), vload16(0, mom + (size_t)4 * count + i0),
        vload16(0, mom + (size_t)5 * count + i0), vload16(0, mom + (size_t)6 * count + i0),
        vload16(0, mom + (size_t)7 * count + i0), vload16(0, mom + (size_t)8 * count + i0), o);
    /* o = p + n <m, n>, as sf_add(p, sf_scale(n, sf_dot(m, n))) */
    float16 d = mx * o[3] + my * o[4] + mz * o[5];
    int16 keep = convert_int16(vload16(0, iso + i0)) != 0;
    vstore16(keep ? x : x + o[3] * d, 0, sx + i0);
    vstore16(keep ? y : y + o[4] * d, 0, sy + i0);
    vstore16(keep ? z : z + o[5] * d, 0, sz + i0);
    return;
  }
  for (uint g = i0; g < count; ++g) {
    sf_vec3 p = sf_v3(px[off + g], py[off + g], pz[off + g]);
    sf_vec3 m = sf_v3(mom[g], mom[(size_t)count + g], mom[(size_t)2 * count + g]);
    sf_sym3 M = sf_load_sym3(mom + (size_t)3 * count, count, g);
    sf_eig3 eg = sf_eig_sym3(M);
    sf_vec3 n = eg.vec[0];
    sf_vec3 o = sf_add(p, sf_scale(n, sf_dot(m, n)));
    const int keep = iso[g] != 0;
    sx[g] = keep ? p.x : o.x;
    sy[g] = keep ? p.y : o.y;
    sz[g] = keep ? p.z : o.z;
  }
}
