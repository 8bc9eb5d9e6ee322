/* descriptors.cl: the G x G height descriptor of each point by RBF interpolation of its ball's
 * samples in the tangent frame, then the orientation rule (ALGORITHM.md section 4). */
#pragma OPENCL FP_CONTRACT OFF
#include "common/sf_morton.h"
#include "common/sf_geom.h"
#include "common/sf_block.h"

#ifndef WG_SIZE
#define WG_SIZE 64
#endif
/* Descriptor grid G (nodes per side). */
#ifndef GRID
#define GRID 4
#endif
/* 1: Gaussian RBF solve on the nearest samples (falls back to Shepard where it fails);
 * 0: normalised Gaussian (Shepard) only, without the solver's private arrays. */
#ifndef RBF_SOLVE
#define RBF_SOLVE 0
#endif
/* Most samples kept by the RBF solve (the nearest ones); the host's cap is <= this. */
#ifndef MAX_RBF_SAMPLES
#define MAX_RBF_SAMPLES 64
#endif

#define SF_NODES (GRID * GRID)
#define SF_VALUE_HEIGHT_OF_V 0

typedef struct {
  float a, b, h;
} sf_sample;

/* Tangent coordinates and value of ball member q (window index lq) around p_S. */
inline sf_sample sf_make_sample(uint lq, sf_vec3 ps, sf_vec3 n, sf_vec3 t1, sf_vec3 t2,
                                int value, __global const float *sx, __global const float *sy,
                                __global const float *sz, __global const float *vx,
                                __global const float *vy, __global const float *vz,
                                __global const float *px, __global const float *py,
                                __global const float *pz) {
  sf_vec3 d = sf_sub(sf_v3(sx[lq], sy[lq], sz[lq]), ps);
  sf_sample r;
  r.a = sf_dot(d, t1);
  r.b = sf_dot(d, t2);
  if (value == SF_VALUE_HEIGHT_OF_V)
    r.h = sf_dot(sf_v3(vx[lq], vy[lq], vz[lq]), n);
  else
    r.h = sf_dot(sf_sub(sf_v3(px[lq], py[lq], pz[lq]), ps), n);
  return r;
}

/* Gaussian kernel exp(-|u - w|^2 / (2 s^2)), inv2s2 = 1 / (2 s^2), written as the reference. */
inline float sf_rbf(float ua, float ub, float wa, float wb, float inv2s2) {
  float da = ua - wa;
  float db = ub - wb;
  return SF_EXP(-((da * da + db * db) * inv2s2));
}

/* Adds sample smp's kernel weight at every grid node to sw and its weighted value to swh. */
inline void sf_splat(sf_sample smp, const float *node, float inv2s2, float *sw, float *swh) {
  for (int j = 0; j < GRID; ++j)
    for (int ii = 0; ii < GRID; ++ii) {
      float w = sf_rbf(smp.a, smp.b, node[ii], node[j], inv2s2);
      int k = SF_NODE(ii, j, GRID);
      sw[k] = sw[k] + w;
      swh[k] = swh[k] + w * smp.h;
    }
}

/* spacing = 2r / G; node i at -r + (i + 0.5) * spacing along t1 (t2 for j). */
__kernel void descriptors(uint first, uint count, uint base, __global const float *sx,
                          __global const float *sy, __global const float *sz, SF_TREE_ARGS,
                          float r, float spacing, float inv2s2, int value,
                          int rbf_samples, float ridge, __global const float *vx,
                          __global const float *vy, __global const float *vz,
                          __global const float *px, __global const float *py,
                          __global const float *pz, __global const float *nx,
                          __global const float *ny, __global const float *nz,
                          __global const float *t1x_in, __global const float *t1y_in,
                          __global const float *t1z_in, __global const uchar *flags,
                          __global float *desc, __global float *t1x, __global float *t1y,
                          __global float *t1z) {
  uint g = get_global_id(0);
  if (g >= count) return;
  const float r2 = r * r; /* as the host computes it */
  uint i = first + g;
  uint li = i - base;
  sf_vec3 t1 = sf_v3(t1x_in[li], t1y_in[li], t1z_in[li]);
  float d[SF_NODES];
  for (int k = 0; k < SF_NODES; ++k) d[k] = 0.0f;
  float node[GRID];
  for (int k = 0; k < GRID; ++k) node[k] = -r + ((float)k + 0.5f) * spacing;
  if (!(flags[li] & SF_FLAG_ISOLATED)) {
    sf_vec3 ps = sf_v3(sx[li], sy[li], sz[li]);
    sf_vec3 n = sf_v3(nx[li], ny[li], nz[li]);
    sf_vec3 t2 = sf_cross(n, t1);
    sf_cells cl;
  sf_ball_cells(ps.x, ps.y, ps.z, r, SF_TREE_PASS, &cl);
    int solved = 0;
#if RBF_SOLVE
    {
      /* The rbf_samples ball members nearest to p_S, ascending distance, ties in canonical
       * order (a stable insertion), as the reference's stable sort. */
      float best_d2[MAX_RBF_SAMPLES];
      uint best[MAX_RBF_SAMPLES];
      int m = 0;
      const int cap = min(rbf_samples, MAX_RBF_SAMPLES);
      SF_FOR_CELL_LIST(cl, s0, s1) {
        for (uint s = s0; s < s1; ++s) {
          uint ls = s - base;
          float e2 = sf_dist2(sx[ls], sy[ls], sz[ls], ps.x, ps.y, ps.z);
          if (!(e2 <= r2)) continue;
          if (m == cap && !(e2 < best_d2[m - 1])) continue;
          int at = m < cap ? m : m - 1;
          while (at > 0 && best_d2[at - 1] > e2) {
            best_d2[at] = best_d2[at - 1];
            best[at] = best[at - 1];
            --at;
          }
          best_d2[at] = e2;
          best[at] = ls;
          if (m < cap) ++m;
        }
      }
      float K[MAX_RBF_SAMPLES * MAX_RBF_SAMPLES];
      float c[MAX_RBF_SAMPLES], ua[MAX_RBF_SAMPLES], ub[MAX_RBF_SAMPLES];
      for (int a = 0; a < m; ++a) {
        sf_sample smp = sf_make_sample(best[a], ps, n, t1, t2, value, sx, sy, sz, vx, vy, vz,
                                       px, py, pz);
        ua[a] = smp.a;
        ub[a] = smp.b;
        c[a] = smp.h;
      }
      for (int a = 0; a < m; ++a)
        for (int b = 0; b < m; ++b) {
          float v = sf_rbf(ua[a], ub[a], ua[b], ub[b], inv2s2);
          if (a == b) v = v + ridge;
          K[a * m + b] = v;
        }
      if (sf_cholesky_solve(K, c, m)) {
        solved = 1;
        for (int j = 0; j < GRID; ++j)
          for (int ii = 0; ii < GRID; ++ii) {
            float v = 0.0f;
            for (int a = 0; a < m; ++a) v = v + c[a] * sf_rbf(ua[a], ub[a], node[ii], node[j], inv2s2);
            d[SF_NODE(ii, j, GRID)] = v;
          }
      }
    }
#endif
    if (!solved) {
      /* Shepard: per node, sum(w h) / sum(w) over the ball in canonical order. */
      float sw[SF_NODES], swh[SF_NODES];
      for (int k = 0; k < SF_NODES; ++k) {
        sw[k] = 0.0f;
        swh[k] = 0.0f;
      }
      uint ball[SF_BALL_CACHE];
      uint nb = sf_ball_collect(ps.x, ps.y, ps.z, &cl, sx, sy, sz, base, r2, 0, 0, ball);
      if (nb < SF_BALL_CACHE) { /* the collected members, in canonical order */
#if GRID == 4
        /* All 16 nodes at once, node k = SF_NODE(i, j) in lane k: each lane's sums are the
         * scalar ones in the same order, sf_exp16 is sf_exp lane by lane. */
        const float16 wa = (float16)(node[0], node[1], node[2], node[3], node[0], node[1],
                                     node[2], node[3], node[0], node[1], node[2], node[3],
                                     node[0], node[1], node[2], node[3]);
        const float16 wb = (float16)(node[0], node[0], node[0], node[0], node[1], node[1],
                                     node[1], node[1], node[2], node[2], node[2], node[2],
                                     node[3], node[3], node[3], node[3]);
        float16 sw16 = (float16)(0.0f), swh16 = (float16)(0.0f);
        for (uint q = 0; q < nb; ++q) {
          sf_sample smp =
              sf_make_sample(ball[q], ps, n, t1, t2, value, sx, sy, sz, vx, vy, vz, px, py, pz);
          float16 da = (float16)(smp.a) - wa;
          float16 db = (float16)(smp.b) - wb;
          float16 w = sf_exp16(-((da * da + db * db) * inv2s2));
          sw16 = sw16 + w;
          swh16 = swh16 + w * smp.h;
        }
        vstore16(sw16, 0, sw);
        vstore16(swh16, 0, swh);
#else
        for (uint q = 0; q < nb; ++q) {
          sf_sample smp =
              sf_make_sample(ball[q], ps, n, t1, t2, value, sx, sy, sz, vx, vy, vz, px, py, pz);
          sf_splat(smp, node, inv2s2, sw, swh);
        }
#endif
      } else {
        SF_FOR_CELL_LIST(cl, s0, s1) {
          for (uint s = s0; s < s1; ++s) {
            uint ls = s - base;
            if (!(sf_dist2(ps.x, ps.y, ps.z, sx[ls], sy[ls], sz[ls]) <= r2)) continue;
            sf_sample smp =
                sf_make_sample(ls, ps, n, t1, t2, value, sx, sy, sz, vx, vy, vz, px, py, pz);
            sf_splat(smp, node, inv2s2, sw, swh);
          }
        }
      }
      for (int k = 0; k < SF_NODES; ++k) d[k] = sw[k] > 0.0f ? swh[k] / sw[k] : 0.0f;
    }
    if (sf_orientation_flip(d, GRID)) {
      sf_rotate180(d, GRID);
      t1 = sf_scale(t1, -1.0f);
    }
  }
  for (int k = 0; k < SF_NODES; ++k) desc[(size_t)g * SF_NODES + k] = d[k];
  t1x[g] = t1.x;
  t1y[g] = t1.y;
  t1z[g] = t1.z;
}
