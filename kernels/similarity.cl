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

/* Descriptors node-major for the similarity kernel: desc_t[k * stride + j] = desc[j * G^2 + k]
 * for the span window points j, so that SF_CHUNK consecutive candidates' node k is one vector
 * load. stride >= span + SF_CHUNK: a chunk may read past a cell's last point (lanes unused). */
#define SF_CHUNK 8
__kernel void transpose_descriptors(uint span, uint stride, __global const float *desc,
                                    __global float *desc_t) {
  uint j = get_global_id(0);
  if (j >= span) return;
  for (int k = 0; k < SF_NODES; ++k) desc_t[(size_t)k * stride + j] = desc[(size_t)j * SF_NODES + k];
}

/* Candidates are taken SF_CHUNK at a time: the distance of each lane is the scalar one (node
 * order, d2 = d2 + e * e, no contraction), so weights and sums are those of a one-by-one walk;
 * lanes past the cell's end and isolated candidates are skipped in the accumulation. */
__kernel void similarity(uint first, uint count, uint base, __global const float *sx,
                         __global const float *sy, __global const float *sz, SF_TREE_ARGS,
                         int search, float inv_sigma2, __global const float *desc,
                         __global const float *desc_t, uint stride,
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
      for (int k = 0; k < SF_NODES; ++k) {
        float8 e = (float8)(P[k]) - vload8(0, desc_t + (size_t)k * stride + ls);
        d2 = d2 + e * e;
      }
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
