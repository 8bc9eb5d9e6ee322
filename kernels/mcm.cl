/* mcm.cl: one mean-curvature-motion step: each point projected on the regression plane of its
 * ball (ALGORITHM.md section 2), and the ball counts used by the inverse-density weights. */
#pragma OPENCL FP_CONTRACT OFF
#include "common/sf_morton.h"
#include "common/sf_geom.h"
#include "common/sf_block.h"

#ifndef WG_SIZE
#define WG_SIZE 64
#endif

/* One work-item per point of [first, first + count) in sorted order. Neighbour slot s is read
 * at s - base (the window of the batch). Output index i - first. */
/* Inverse-density weight 1 / |B(p)| of every point, for the weighted MCM variant. */
__kernel void ball_weights(uint first, uint count, uint base, __global const float *px,
                         __global const float *py, __global const float *pz, SF_TREE_ARGS,
                         float r, __global float *out_w) {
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

/* ball_w: the weights of ball_weights, read only when weighted != 0 (any buffer otherwise). */
__kernel void mcm_step(uint first, uint count, uint base, __global const float *px,
                       __global const float *py, __global const float *pz, SF_TREE_ARGS, float r, int weighted, __global const float *ball_w, __global float *sx,
                       __global float *sy, __global float *sz, __global uchar *flags) {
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
    sx[g] = x;
    sy[g] = y;
    sz[g] = z;
    flags[g] = (uchar)(flags[g] | SF_FLAG_ISOLATED_MCM);
    return;
  }
  const int cached = k < SF_BALL_CACHE;
  float wsum = 0.0f;
  sf_vec3 sum = sf_v3(0.0f, 0.0f, 0.0f);
  if (cached) { /* the collected members, in canonical order */
    for (uint j = 0; j < k; ++j) {
      uint ls = ball[j];
      sf_vec3 d = sf_sub(sf_v3(px[ls], py[ls], pz[ls]), p);
      if (weighted) {
        float w = ball_w[ls];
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
          if (weighted) {
            float w = ball_w[s - base];
            wsum = wsum + w;
            sum = sf_add(sum, sf_scale(d, w));
          } else {
            sum = sf_add(sum, d);
          }
        }
      }
    }
  }
  float inv = weighted ? 1.0f / wsum : 1.0f / (float)k;
  sf_vec3 m = sf_scale(sum, inv);
  sf_sym3 M = sf_sym3_zero();
  if (cached) {
    for (uint j = 0; j < k; ++j) {
      uint ls = ball[j];
      sf_vec3 e = sf_sub(sf_sub(sf_v3(px[ls], py[ls], pz[ls]), p), m);
      if (weighted)
        M = sf_sym3_add_outer_w(M, e, ball_w[ls]);
      else
        M = sf_sym3_add_outer(M, e);
    }
  } else {
    SF_FOR_CELL_LIST(cl, s0, s1) {
      for (uint s = s0; s < s1; ++s) {
        sf_vec3 q = sf_v3(px[s - base], py[s - base], pz[s - base]);
        if (sf_dist2(x, y, z, q.x, q.y, q.z) <= r2) {
          sf_vec3 e = sf_sub(sf_sub(q, p), m);
          if (weighted)
            M = sf_sym3_add_outer_w(M, e, ball_w[s - base]);
          else
            M = sf_sym3_add_outer(M, e);
        }
      }
    }
  }
  M = sf_sym3_scale(M, inv);
  sf_eig3 eg = sf_eig_sym3(M);
  sf_vec3 n = eg.vec[0];
  sf_vec3 o = sf_add(p, sf_scale(n, sf_dot(m, n)));
  sx[g] = o.x;
  sy[g] = o.y;
  sz[g] = o.z;
}
