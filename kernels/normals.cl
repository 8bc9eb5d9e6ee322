/* normals.cl: oriented PCA normals of the smooth cloud (ALGORITHM.md section 3). */
#pragma OPENCL FP_CONTRACT OFF
#include "common/sf_block.h"
#include "common/sf_geom.h"
#include "common/sf_morton.h"

#ifndef WG_SIZE
#define WG_SIZE 64
#endif

/* Orientation modes, as the host passes them. */
#define SF_ORIENT_AWAY 0   /* ref = p_S - point */
#define SF_ORIENT_TOWARD 1 /* ref = point - p_S */
#define SF_ORIENT_INPUT 2  /* ref = input normal */

/* First half: the ball's covariance of each point into m (sf_store_sym3, stride >= count, a
 * multiple of 16; work-items count .. stride - 1 write the zero padding), ok[g] = 0 and the
 * isolated flag where the ball is too small. */
__kernel void normals_moments(uint first, uint count, uint stride, uint base,
                              __global const float* px, __global const float* py,
                              __global const float* pz, SF_TREE_ARGS, float r, __global float* m,
                              __global uchar* ok_out, __global uchar* flags) {
  uint g = get_global_id(0);
  if (g >= stride) return;
  if (g >= count) {
    sf_store_sym3(m, stride, g, sf_sym3_zero());
    ok_out[g] = (uchar)0;
    return;
  }
  const float r2 = r * r; /* as the host computes it */
  uint i = first + g;
  sf_vec3 p = sf_v3(px[i - base], py[i - base], pz[i - base]);
  sf_cells cl;
  sf_ball_cells(p.x, p.y, p.z, r, SF_TREE_PASS, &cl);
  int ok = 0;
  sf_sym3 M = sf_pca_cov(p, &cl, px, py, pz, base, r2, &ok);
  sf_store_sym3(m, stride, g, M);
  ok_out[g] = (uchar)ok;
  if (!ok) flags[g] = (uchar)(flags[g] | SF_FLAG_ISOLATED);
}

/* normals_moments for a tile of up to 16 points of one cell per work-item (sf_tile_ball_sums,
 * the bits of sf_pca_cov). tiles: three entries per tile, the batch index of its first point
 * (its points are consecutive), its point count and its cell-table index. Points at window slot
 * g + off (off = first - base); work-item 0 also writes the padding count .. stride - 1. */
__kernel void normals_moments_tiles(uint count, uint stride, uint ntiles,
                                    __global const uint* tiles, uint off, uint base,
                                    __global const float* px, __global const float* py,
                                    __global const float* pz, SF_TREE_ARGS, float r,
                                    __global float* m, __global uchar* ok_out,
                                    __global uchar* flags) {
  uint t = get_global_id(0);
  if (t == 0)
    for (uint g = count; g < stride; ++g) {
      sf_store_sym3(m, stride, g, sf_sym3_zero());
      ok_out[g] = (uchar)0;
    }
  if (t >= ntiles) return;
  const float r2 = r * r; /* as the host computes it */
  uint g0, n, home, ls[SF_TILE];
  sf_tile_slots(tiles, t, off, &g0, &n, &home, ls);
  const sf_tile tl = sf_tile_load(ls, n, r, px, py, pz, grid_min_x, grid_min_y, grid_min_z,
                                  grid_inv_cell, grid_dim);
  sf_tile_sums b =
      sf_tile_ball_sums(tl, home, r2, px, py, pz, base, cell_start, cell_count, cell_nbr);
  int k[SF_TILE];
  float o[6][SF_TILE];
  vstore16(b.k, 0, k);
  sf_tile_store_cov(&b, &o[0][0]);
  for (uint l = 0; l < n; ++l) {
    const uint g = g0 + l;
    const int ok = (uint)k[l] >= SF_MIN_BALL;
    for (int j = 0; j < 6; ++j) m[(size_t)j * stride + g] = ok ? o[j][l] : 0.0f;
    ok_out[g] = (uchar)ok;
    if (!ok) flags[g] = (uchar)(flags[g] | SF_FLAG_ISOLATED);
  }
}

/* Second half, 16 points per work-item (eigen solves on float16 lanes): the smallest
 * eigenvector, oriented, or (0, 0, 1) where ok == 0. Positions at px[off + g]. */
__kernel void normals_finish(uint count, uint stride, uint off, __global const float* px,
                             __global const float* py, __global const float* pz, int mode, float ox,
                             float oy, float oz, __global const float* inx,
                             __global const float* iny, __global const float* inz,
                             __global const float* m, __global const uchar* ok_in,
                             __global float* nx, __global float* ny, __global float* nz) {
  uint i0 = get_global_id(0) * 16u;
  if (i0 >= count) return;
  sf_eig3 e[16];
  sf_eig16(m, stride, i0, e);
  for (uint l = 0; l < 16u && i0 + l < count; ++l) {
    uint g = i0 + l;
    sf_vec3 n = sf_v3(0.0f, 0.0f, 1.0f);
    if (ok_in[g]) {
      n = e[l].vec[0];
      sf_vec3 p = sf_v3(px[off + g], py[off + g], pz[off + g]);
      sf_vec3 ref;
      if (mode == SF_ORIENT_AWAY)
        ref = sf_sub(p, sf_v3(ox, oy, oz));
      else if (mode == SF_ORIENT_TOWARD)
        ref = sf_sub(sf_v3(ox, oy, oz), p);
      else
        ref = sf_v3(inx[g], iny[g], inz[g]);
      if (sf_dot(n, ref) < 0.0f) n = sf_scale(n, -1.0f);
    }
    nx[g] = n.x;
    ny[g] = n.y;
    nz[g] = n.z;
  }
}
