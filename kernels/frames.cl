/* frames.cl: first principal direction t1 from the covariance of the neighbours' normals
 * (ALGORITHM.md section 3); t2 = n x t1 is implied. */
#pragma OPENCL FP_CONTRACT OFF
#include "common/sf_morton.h"
#include "common/sf_geom.h"
#include "common/sf_block.h"

#ifndef WG_SIZE
#define WG_SIZE 64
#endif

/* Normals and flags are read at s - base (window), t1 and the output flags at i - first. */
__kernel void frames(uint first, uint count, uint base, __global const float *px,
                     __global const float *py, __global const float *pz, SF_TREE_ARGS, float r, float frame_gap, __global const float *nx, __global const float *ny,
                     __global const float *nz, __global const uchar *flags_in,
                     __global float *t1x, __global float *t1y, __global float *t1z,
                     __global uchar *flags_out) {
  uint g = get_global_id(0);
  if (g >= count) return;
  const float r2 = r * r; /* as the host computes it */
  uint i = first + g;
  uint li = i - base;
  sf_vec3 n = sf_v3(nx[li], ny[li], nz[li]);
  uchar f = flags_in[li];
  if (f & SF_FLAG_ISOLATED) {
    sf_vec3 t = sf_fallback_tangent(n);
    t1x[g] = t.x;
    t1y[g] = t.y;
    t1z[g] = t.z;
    flags_out[g] = f;
    return;
  }
  sf_vec3 p = sf_v3(px[li], py[li], pz[li]);
  sf_cells cl;
  sf_ball_cells(p.x, p.y, p.z, r, SF_TREE_PASS, &cl);
  uint ball[SF_BALL_CACHE];
  uint k = sf_ball_collect(p.x, p.y, p.z, &cl, px, py, pz, base, r2, 1, flags_in, ball);
  float inv = 1.0f / (float)k;
  sf_vec3 sum = sf_v3(0.0f, 0.0f, 0.0f);
  sf_sym3 C = sf_sym3_zero();
  if (k < SF_BALL_CACHE) { /* both passes over the collected members, in canonical order */
    for (uint j = 0; j < k; ++j) {
      uint ls = ball[j];
      sf_vec3 q = sf_v3(nx[ls], ny[ls], nz[ls]);
      if (sf_dot(q, n) < 0.0f) q = sf_scale(q, -1.0f);
      sum = sf_add(sum, q);
    }
    sf_vec3 m = sf_scale(sum, inv);
    for (uint j = 0; j < k; ++j) {
      uint ls = ball[j];
      sf_vec3 q = sf_v3(nx[ls], ny[ls], nz[ls]);
      if (sf_dot(q, n) < 0.0f) q = sf_scale(q, -1.0f);
      C = sf_sym3_add_outer(C, sf_sub(q, m));
    }
  } else { /* a ball larger than the cache: scan the cells twice */
    SF_FOR_CELL_LIST(cl, s0, s1) {
      for (uint s = s0; s < s1; ++s) {
        uint ls = s - base;
        if (flags_in[ls] & SF_FLAG_ISOLATED) continue;
        if (!(sf_dist2(p.x, p.y, p.z, px[ls], py[ls], pz[ls]) <= r2)) continue;
        sf_vec3 q = sf_v3(nx[ls], ny[ls], nz[ls]);
        if (sf_dot(q, n) < 0.0f) q = sf_scale(q, -1.0f);
        sum = sf_add(sum, q);
      }
    }
    sf_vec3 m = sf_scale(sum, inv);
    SF_FOR_CELL_LIST(cl, s0, s1) {
      for (uint s = s0; s < s1; ++s) {
        uint ls = s - base;
        if (flags_in[ls] & SF_FLAG_ISOLATED) continue;
        if (!(sf_dist2(p.x, p.y, p.z, px[ls], py[ls], pz[ls]) <= r2)) continue;
        sf_vec3 q = sf_v3(nx[ls], ny[ls], nz[ls]);
        if (sf_dot(q, n) < 0.0f) q = sf_scale(q, -1.0f);
        C = sf_sym3_add_outer(C, sf_sub(q, m));
      }
    }
  }
  C = sf_sym3_scale(C, inv);
  sf_eig3 eg = sf_eig_sym3(C);
  sf_vec3 e1 = eg.vec[2];
  sf_vec3 proj = sf_sub(e1, sf_scale(n, sf_dot(e1, n)));
  sf_vec3 t;
  if (eg.val[2] - eg.val[1] < frame_gap || sf_norm(proj) < 1e-3f) {
    t = sf_fallback_tangent(n);
    f = (uchar)(f | SF_FLAG_DEGENERATE);
  } else {
    t = sf_normalize(proj);
  }
  t1x[g] = t.x;
  t1y[g] = t.y;
  t1z[g] = t.z;
  flags_out[g] = f;
}
