/* similarity.cl: similarity weights over the candidate block and the final update
 * (ALGORITHM.md section 5). */
#pragma OPENCL FP_CONTRACT OFF
#include "common/sf_block.h"
#include "common/sf_geom.h"
#include "common/sf_morton.h"

#ifndef WG_SIZE
#define WG_SIZE 64
#endif
#ifndef GRID
#define GRID 4
#endif
#define SF_NODES (GRID * GRID)

/* Each point's height in its own frame, v = (<V, t1>, <V, t2>, <V, n>), once per point. */
__kernel void local_heights(uint count, __global const float* vx, __global const float* vy,
                            __global const float* vz, __global const float* nx,
                            __global const float* ny, __global const float* nz,
                            __global const float* t1x, __global const float* t1y,
                            __global const float* t1z, __global float* hx, __global float* hy,
                            __global float* hz) {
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

/* Points per tile (one work-item): the lanes of one float8 or float16. */
#ifndef SF_SIM_TILE
#define SF_SIM_TILE 16
#endif
#if SF_SIM_TILE == 16
#define sf_floatT float16
#define sf_expT sf_exp16
#define sf_vloadT vload16
#define sf_vstoreT vstore16
#elif SF_SIM_TILE == 8
#define sf_floatT float8
#define sf_expT sf_exp8
#define sf_vloadT vload8
#define sf_vstoreT vstore8
#else
#error "SF_SIM_TILE must be 8 or 16"
#endif

/* One work-item per tile of up to SF_SIM_TILE consecutive points of one octree cell: they share
 * the candidate block, walked once in canonical order. Per candidate, its descriptor row is
 * broadcast against the tile's own descriptors (node k of the tile's points in one vector), so
 * each lane does the scalar reference's operations in its order: d2 over the nodes (d2 = d2 +
 * e * e, no contraction), w = sf_exp(-((d2 / nodes) / sigma^2)) (sf_expT: sf_exp lane by lane),
 * then ws and the weighted heights, candidate after candidate. An isolated candidate is skipped
 * by all lanes at once (one scalar test). tiles: three entries per tile, the batch index of its
 * first point, its point count and its cell-table index; batch point g is window slot g + off
 * (off = first - base), cell slots s are window slots s - base. */
__kernel void similarity(
    uint ntiles, __global const uint* tiles, uint off, uint base, __global const float* sx,
    __global const float* sy, __global const float* sz, SF_TREE_ARGS, int search, float inv_sigma2,
    __global const float* desc, __global const float* hx, __global const float* hy,
    __global const float* hz, __global const uchar* flags, __global const float* px,
    __global const float* py, __global const float* pz, __global const float* nx,
    __global const float* ny, __global const float* nz, __global const float* t1x,
    __global const float* t1y, __global const float* t1z, __global float* ox, __global float* oy,
    __global float* oz, __global float* wsum_out, __global uint* ncand_out) {
  const uint t = get_global_id(0);
  if (t >= ntiles) return;
  const uint g0 = tiles[3 * t], n = tiles[3 * t + 1];
  const uint l0 = g0 + off; /* window slot of the tile's first point */
  /* The tile's descriptors, node k of its points in P[k]; lanes n.. repeat the first point. */
  sf_floatT P[SF_NODES];
  {
    float tmp[SF_NODES][SF_SIM_TILE];
    for (uint l = 0; l < SF_SIM_TILE; ++l) {
      const size_t row = (size_t)(l0 + (l < n ? l : 0u)) * SF_NODES;
      for (int k = 0; k < SF_NODES; ++k) tmp[k][l] = desc[row + k];
    }
    for (int k = 0; k < SF_NODES; ++k) P[k] = sf_vloadT(0, tmp[k]);
  }
  /* The points of a cell have the cell's coordinates: the first point's block is the tile's. */
  sf_block blk = sf_block_around(sx[l0], sy[l0], sz[l0], search, grid_min_x, grid_min_y, grid_min_z,
                                 grid_inv_cell, grid_dim);
  const float inv_nodes = 1.0f / (float)SF_NODES;
  sf_floatT ws = (sf_floatT)(0.0f);
  sf_floatT ax = ws, ay = ws, az = ws;
  uint nc = 0;
  SF_FOR_CELLS(blk, s0, s1) {
    for (uint s = s0; s < s1; ++s) {
      const uint ls = s - base;
      if (flags[ls] & SF_FLAG_ISOLATED) continue;
      __global const float* q = desc + (size_t)ls * SF_NODES;
      sf_floatT d2 = (sf_floatT)(0.0f);
      for (int k = 0; k < SF_NODES; ++k) {
        const sf_floatT e = P[k] - q[k];
        d2 = d2 + e * e;
      }
      const sf_floatT w = sf_expT(-((d2 * inv_nodes) * inv_sigma2));
      ws = ws + w;
      ax = ax + hx[ls] * w;
      ay = ay + hy[ls] * w;
      az = az + hz[ls] * w;
      ++nc;
    }
  }
  float tws[SF_SIM_TILE], tax[SF_SIM_TILE], tay[SF_SIM_TILE], taz[SF_SIM_TILE];
  sf_vstoreT(ws, 0, tws);
  sf_vstoreT(ax, 0, tax);
  sf_vstoreT(ay, 0, tay);
  sf_vstoreT(az, 0, taz);
  for (uint l = 0; l < n; ++l) {
    const uint g = g0 + l, li = l0 + l;
    if (flags[li] & SF_FLAG_ISOLATED) {
      ox[g] = px[li];
      oy[g] = py[li];
      oz[g] = pz[li];
      wsum_out[g] = 0.0f;
      ncand_out[g] = 0u;
      continue;
    }
    sf_vec3 delta = sf_v3(tax[l] / tws[l], tay[l] / tws[l], taz[l] / tws[l]);
    sf_vec3 ps = sf_v3(sx[li], sy[li], sz[li]);
    sf_vec3 nn = sf_v3(nx[li], ny[li], nz[li]);
    sf_vec3 t1 = sf_v3(t1x[li], t1y[li], t1z[li]);
    sf_vec3 t2 = sf_cross(nn, t1);
    sf_vec3 o = sf_add(
        ps, sf_add(sf_add(sf_scale(t1, delta.x), sf_scale(t2, delta.y)), sf_scale(nn, delta.z)));
    ox[g] = o.x;
    oy[g] = o.y;
    oz[g] = o.z;
    wsum_out[g] = tws[l];
    ncand_out[g] = nc;
  }
}
