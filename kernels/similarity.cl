/* similarity.cl: similarity weights over the candidate block and the final update
 * (ALGORITHM.md section 5). */
#pragma OPENCL FP_CONTRACT OFF
#include "common/sf_morton.h"
#include "common/sf_geom.h"
#include "common/sf_block.h"

#ifndef WG_SIZE
#define WG_SIZE 64
#endif
#ifndef GRID
#define GRID 4
#endif
#define SF_NODES (GRID * GRID)

/* Each point's height in its own frame, v = (<V, t1>, <V, t2>, <V, n>), once per point. */
__kernel void local_heights(uint count, __global const float *vx, __global const float *vy,
                            __global const float *vz, __global const float *nx,
                            __global const float *ny, __global const float *nz,
                            __global const float *t1x, __global const float *t1y,
                            __global const float *t1z, __global float *hx, __global float *hy,
                            __global float *hz) {
  uint g = get_global_id(0);
  if (g >= count) return;
  sf_vec3 V = sf_v3(vx[g], vy[g], vz[g]);
  sf_vec3 n = sf_v3(nx[g], ny[g], nz[g]);
  sf_vec3 t1 = sf_v3(t1x[g], t1y[g], t1z[g]);
  sf_vec3 t2 = sf_cross(n, t1);
  hx[g] = sf_dot(V, t1);
  hy[g] = sf_dot(V, t2);
  hz[g] = sf_dot(V, n);
}

/* Candidates are read SF_CHUNK at a time straight from the point-major descriptors (one row of
 * SF_NODES floats per point, consecutive points in consecutive rows): node k of the chunk's
 * candidates is gathered into one float8, so no node-major copy is needed (64 bytes per point
 * less at G = 4). Rows past the window's last point are clamped to it (their lanes are unused). */
#define SF_CHUNK 8
#if SF_NODES == 16
/* One step of the 8 x 8 transpose of rows a..h: (a, b), (c, d), ... = the interleaved lanes of
 * (a, e), (b, f), (c, g), (d, h). Three steps leave lane k of every row in the k-th vector
 * (one two-source permute per vector). */
#define SF_TR_LO (uint8)(0, 8, 1, 9, 2, 10, 3, 11)
#define SF_TR_HI (uint8)(4, 12, 5, 13, 6, 14, 7, 15)
#define SF_TR_STEP(a, b, c, d, e, f, g, h)                                      \
  {                                                                             \
    float8 n0 = shuffle2(a, e, SF_TR_LO), n1 = shuffle2(a, e, SF_TR_HI);        \
    float8 n2 = shuffle2(b, f, SF_TR_LO), n3 = shuffle2(b, f, SF_TR_HI);        \
    float8 n4 = shuffle2(c, g, SF_TR_LO), n5 = shuffle2(c, g, SF_TR_HI);        \
    float8 n6 = shuffle2(d, h, SF_TR_LO), n7 = shuffle2(d, h, SF_TR_HI);        \
    a = n0, b = n1, c = n2, d = n3, e = n4, f = n5, g = n6, h = n7;             \
  }
#define SF_TR8(a, b, c, d, e, f, g, h) \
  SF_TR_STEP(a, b, c, d, e, f, g, h)   \
  SF_TR_STEP(a, b, c, d, e, f, g, h)   \
  SF_TR_STEP(a, b, c, d, e, f, g, h)
#define SF_ACC8(k, v)                     \
  {                                       \
    float8 e_ = (float8)(P[k]) - (v);     \
    d2 = d2 + e_ * e_;                    \
  }
#endif

/* Candidates are taken SF_CHUNK at a time: the distance of each lane is the scalar one (node
 * order, d2 = d2 + e * e, no contraction), so weights and sums are those of a one-by-one walk;
 * lanes past the cell's end and isolated candidates are skipped in the accumulation. */
__kernel void similarity(uint first, uint count, uint base, __global const float *sx,
                         __global const float *sy, __global const float *sz, SF_TREE_ARGS,
                         int search, float inv_sigma2, __global const float *desc,
                         uint last,
                         __global const float *hx, __global const float *hy,
                         __global const float *hz, __global const uchar *flags,
                         __global const float *px, __global const float *py,
                         __global const float *pz, __global const float *nx,
                         __global const float *ny, __global const float *nz,
                         __global const float *t1x, __global const float *t1y,
                         __global const float *t1z, __global float *ox, __global float *oy,
                         __global float *oz, __global float *wsum_out,
                         __global uint *ncand_out) {
  uint g = get_global_id(0);
  if (g >= count) return;
  uint i = first + g;
  uint li = i - base;
  if (flags[li] & SF_FLAG_ISOLATED) {
    ox[g] = px[li];
    oy[g] = py[li];
    oz[g] = pz[li];
    wsum_out[g] = 0.0f;
    ncand_out[g] = 0u;
    return;
  }
  float P[SF_NODES];
  for (int k = 0; k < SF_NODES; ++k) P[k] = desc[(size_t)li * SF_NODES + k];
  sf_vec3 ps = sf_v3(sx[li], sy[li], sz[li]);
  sf_block blk = sf_block_around(ps.x, ps.y, ps.z, search, grid_min_x, grid_min_y, grid_min_z,
                                 grid_inv_cell, grid_dim);
  const float inv_nodes = 1.0f / (float)SF_NODES;
  float ws = 0.0f;
  sf_vec3 acc = sf_v3(0.0f, 0.0f, 0.0f);
  uint nc = 0;
  float lane[SF_CHUNK];
  SF_FOR_CELLS(blk, s0, s1) {
    for (uint s = s0; s < s1; s += SF_CHUNK) {
      uint ls = s - base;
      float8 d2 = (float8)(0.0f);
#if SF_NODES == 16
      /* G = 4: a row is one float16 load; nodes 0-7 and 8-15 of the 8 rows transposed so that
       * the k-th vector holds node k of the chunk's candidates. */
      float16 r0 = vload16(0, desc + (size_t)min(ls, last) * 16);
      float16 r1 = vload16(0, desc + (size_t)min(ls + 1u, last) * 16);
      float16 r2 = vload16(0, desc + (size_t)min(ls + 2u, last) * 16);
      float16 r3 = vload16(0, desc + (size_t)min(ls + 3u, last) * 16);
      float16 r4 = vload16(0, desc + (size_t)min(ls + 4u, last) * 16);
      float16 r5 = vload16(0, desc + (size_t)min(ls + 5u, last) * 16);
      float16 r6 = vload16(0, desc + (size_t)min(ls + 6u, last) * 16);
      float16 r7 = vload16(0, desc + (size_t)min(ls + 7u, last) * 16);
      float8 a0 = r0.lo, a1 = r1.lo, a2 = r2.lo, a3 = r3.lo, a4 = r4.lo, a5 = r5.lo, a6 = r6.lo,
             a7 = r7.lo;
      float8 b0 = r0.hi, b1 = r1.hi, b2 = r2.hi, b3 = r3.hi, b4 = r4.hi, b5 = r5.hi, b6 = r6.hi,
             b7 = r7.hi;
      SF_TR8(a0, a1, a2, a3, a4, a5, a6, a7)
      SF_TR8(b0, b1, b2, b3, b4, b5, b6, b7)
      SF_ACC8(0, a0) SF_ACC8(1, a1) SF_ACC8(2, a2) SF_ACC8(3, a3)
      SF_ACC8(4, a4) SF_ACC8(5, a5) SF_ACC8(6, a6) SF_ACC8(7, a7)
      SF_ACC8(8, b0) SF_ACC8(9, b1) SF_ACC8(10, b2) SF_ACC8(11, b3)
      SF_ACC8(12, b4) SF_ACC8(13, b5) SF_ACC8(14, b6) SF_ACC8(15, b7)
#else
      size_t row[SF_CHUNK];
      for (uint j = 0; j < SF_CHUNK; ++j) row[j] = (size_t)min(ls + j, last) * SF_NODES;
      for (int k = 0; k < SF_NODES; ++k) {
        float8 q = (float8)(desc[row[0] + k], desc[row[1] + k], desc[row[2] + k],
                            desc[row[3] + k], desc[row[4] + k], desc[row[5] + k],
                            desc[row[6] + k], desc[row[7] + k]);
        float8 e = (float8)(P[k]) - q;
        d2 = d2 + e * e;
      }
#endif
      /* the weights of the chunk's lanes at once (sf_exp8: sf_exp lane by lane) */
      vstore8(sf_exp8(-((d2 * inv_nodes) * inv_sigma2)), 0, lane);
      uint m = min((uint)SF_CHUNK, s1 - s);
      for (uint j = 0; j < m; ++j) {
        uint lj = ls + j;
        if (flags[lj] & SF_FLAG_ISOLATED) continue;
        float w = lane[j];
        ws = ws + w;
        acc = sf_add(acc, sf_scale(sf_v3(hx[lj], hy[lj], hz[lj]), w));
        ++nc;
      }
    }
  }
  sf_vec3 delta = sf_v3(acc.x / ws, acc.y / ws, acc.z / ws);
  sf_vec3 n = sf_v3(nx[li], ny[li], nz[li]);
  sf_vec3 t1 = sf_v3(t1x[li], t1y[li], t1z[li]);
  sf_vec3 t2 = sf_cross(n, t1);
  sf_vec3 o = sf_add(ps, sf_add(sf_add(sf_scale(t1, delta.x), sf_scale(t2, delta.y)),
                                sf_scale(n, delta.z)));
  ox[g] = o.x;
  oy[g] = o.y;
  oz[g] = o.z;
  wsum_out[g] = ws;
  ncand_out[g] = nc;
}
