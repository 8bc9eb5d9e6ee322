/* frames.cl: first principal direction t1 from the covariance of the neighbours' normals
 * (ALGORITHM.md section 3); t2 = n x t1 is implied. */
#pragma OPENCL FP_CONTRACT OFF
#include "common/sf_block.h"
#include "common/sf_geom.h"
#include "common/sf_morton.h"

#ifndef WG_SIZE
#define WG_SIZE 64
#endif

/* Neighbour ls's normal, flipped to the side of n (normals are unoriented for the frame). */
inline sf_vec3 sf_normal_facing(__global const float* nx, __global const float* ny,
                                __global const float* nz, uint ls, sf_vec3 n) {
  sf_vec3 q = sf_v3(nx[ls], ny[ls], nz[ls]);
  if (sf_dot(q, n) < 0.0f) q = sf_scale(q, -1.0f);
  return q;
}

/* First half: the covariance of each point's neighbour normals into m (sf_store_sym3, stride >=
 * count, a multiple of 16; work-items count .. stride - 1 write the zero padding). Normals and
 * flags are read at s - base (window). Isolated points store zero. */
__kernel void frames_moments(uint first, uint count, uint stride, uint base,
                             __global const float* px, __global const float* py,
                             __global const float* pz, SF_TREE_ARGS, float r,
                             __global const float* nx, __global const float* ny,
                             __global const float* nz, __global const uchar* flags_in,
                             __global float* mom) {
  uint g = get_global_id(0);
  if (g >= stride) return;
  if (g >= count) {
    sf_store_sym3(mom, stride, g, sf_sym3_zero());
    return;
  }
  const float r2 = r * r; /* as the host computes it */
  uint i = first + g;
  uint li = i - base;
  sf_vec3 n = sf_v3(nx[li], ny[li], nz[li]);
  if (flags_in[li] & SF_FLAG_ISOLATED) {
    sf_store_sym3(mom, stride, g, sf_sym3_zero());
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
      sf_vec3 q = sf_normal_facing(nx, ny, nz, ls, n);
      sum = sf_add(sum, q);
    }
    sf_vec3 m = sf_scale(sum, inv);
    for (uint j = 0; j < k; ++j) {
      uint ls = ball[j];
      sf_vec3 q = sf_normal_facing(nx, ny, nz, ls, n);
      C = sf_sym3_add_outer(C, sf_sub(q, m));
    }
  } else { /* a ball larger than the cache: scan the cells twice */
    SF_FOR_CELL_LIST(cl, s0, s1) {
      for (uint s = s0; s < s1; ++s) {
        uint ls = s - base;
        if (flags_in[ls] & SF_FLAG_ISOLATED) continue;
        if (!(sf_dist2(p.x, p.y, p.z, px[ls], py[ls], pz[ls]) <= r2)) continue;
        sf_vec3 q = sf_normal_facing(nx, ny, nz, ls, n);
        sum = sf_add(sum, q);
      }
    }
    sf_vec3 m = sf_scale(sum, inv);
    SF_FOR_CELL_LIST(cl, s0, s1) {
      for (uint s = s0; s < s1; ++s) {
        uint ls = s - base;
        if (flags_in[ls] & SF_FLAG_ISOLATED) continue;
        if (!(sf_dist2(p.x, p.y, p.z, px[ls], py[ls], pz[ls]) <= r2)) continue;
        sf_vec3 q = sf_normal_facing(nx, ny, nz, ls, n);
        C = sf_sym3_add_outer(C, sf_sub(q, m));
      }
    }
  }
  sf_store_sym3(mom, stride, g, sf_sym3_scale(C, inv));
}

/* frames_moments for a tile of up to 16 points of one cell per work-item (sf_tile_normal_sums,
 * the same bits). tiles: as normals_moments_tiles; work-item 0 also writes the padding. */
__kernel void frames_moments_tiles(uint count, uint stride, uint ntiles, __global const uint* tiles,
                                   uint off, uint base, __global const float* px,
                                   __global const float* py, __global const float* pz, SF_TREE_ARGS,
                                   float r, __global const float* nx, __global const float* ny,
                                   __global const float* nz, __global const uchar* flags_in,
                                   __global float* mom) {
  uint t = get_global_id(0);
  if (t == 0)
    for (uint g = count; g < stride; ++g) sf_store_sym3(mom, stride, g, sf_sym3_zero());
  if (t >= ntiles) return;
  const float r2 = r * r; /* as the host computes it */
  uint g0, n, home, ls[SF_TILE];
  sf_tile_slots(tiles, t, off, &g0, &n, &home, ls);
  float ux[SF_TILE], uy[SF_TILE], uz[SF_TILE];
  for (uint l = 0; l < SF_TILE; ++l) {
    ux[l] = nx[ls[l]];
    uy[l] = ny[ls[l]];
    uz[l] = nz[ls[l]];
  }
  const sf_tile tl = sf_tile_load(ls, n, r, px, py, pz, grid_min_x, grid_min_y, grid_min_z,
                                  grid_inv_cell, grid_dim);
  sf_tile_sums c =
      sf_tile_normal_sums(tl, vload16(0, ux), vload16(0, uy), vload16(0, uz), home, r2, px, py, pz,
                          nx, ny, nz, flags_in, base, cell_start, cell_count, cell_nbr);
  float o[6][SF_TILE];
  sf_tile_store_cov(&c, &o[0][0]);
  for (uint l = 0; l < n; ++l) {
    const uint g = g0 + l;
    const int isolated = (flags_in[ls[l]] & SF_FLAG_ISOLATED) != 0;
    for (int j = 0; j < 6; ++j) mom[(size_t)j * stride + g] = isolated ? 0.0f : o[j][l];
  }
}

/* Second half, 16 points per work-item (eigen solves on float16 lanes): t1 from the largest
 * eigenvector, or the fallback tangent (isolated, or degenerate: flagged). Normals and input
 * flags at nx[off + g] (off = first - base), t1 and the output flags at g. */
__kernel void frames_finish(uint count, uint stride, uint off, float frame_gap,
                            __global const float* nx, __global const float* ny,
                            __global const float* nz, __global const uchar* flags_in,
                            __global const float* mom, __global float* t1x, __global float* t1y,
                            __global float* t1z, __global uchar* flags_out) {
  uint i0 = get_global_id(0) * 16u;
  if (i0 >= count) return;
  sf_eig3 e[16];
  sf_eig16(mom, stride, i0, e);
  for (uint l = 0; l < 16u && i0 + l < count; ++l) {
    uint g = i0 + l;
    sf_vec3 n = sf_v3(nx[off + g], ny[off + g], nz[off + g]);
    uchar f = flags_in[off + g];
    sf_vec3 t;
    if (f & SF_FLAG_ISOLATED) {
      t = sf_fallback_tangent(n);
    } else {
      sf_vec3 e1 = e[l].vec[2];
      sf_vec3 proj = sf_sub(e1, sf_scale(n, sf_dot(e1, n)));
      if (e[l].val[2] - e[l].val[1] < frame_gap || sf_norm(proj) < 1e-3f) {
        t = sf_fallback_tangent(n);
        f = (uchar)(f | SF_FLAG_DEGENERATE);
      } else {
        t = sf_normalize(proj);
      }
    }
    t1x[g] = t.x;
    t1y[g] = t.y;
    t1z[g] = t.z;
    flags_out[g] = f;
  }
}
