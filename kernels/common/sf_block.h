/* sf_block.h: device-side walk over the linear octree's cell table (OpenCL C 1.2 only): the
 * non-empty cells of the block around a cell, in the canonical order of Octree::block_cells. */
#ifndef SF_BLOCK_H
#define SF_BLOCK_H
#ifdef __OPENCL_VERSION__

#include "common/sf_geom.h"
#include "common/sf_morton.h"

#define SF_NO_CELL 0xffffffffu

/* The grid and cell table as kernel arguments see them. */
#define SF_TREE_ARGS                                                                        \
  float grid_min_x, float grid_min_y, float grid_min_z, float grid_inv_cell, uint grid_dim, \
      __global const ulong *cell_key, __global const uint *cell_start,                      \
      __global const uint *cell_count, uint num_cells
#define SF_TREE_PASS                                                                             \
  grid_min_x, grid_min_y, grid_min_z, grid_inv_cell, grid_dim, cell_key, cell_start, cell_count, \
      num_cells

/* Index of key in the ascending cell table, or SF_NO_CELL (an exact match, so any search gives
 * the host's answer). */
inline uint sf_find_cell(__global const ulong* keys, uint n, ulong key) {
  uint lo = 0, hi = n;
  while (lo < hi) {
    uint mid = lo + (hi - lo) / 2u;
    if (keys[mid] < key)
      lo = mid + 1u;
    else
      hi = mid;
  }
  return (lo < n && keys[lo] == key) ? lo : SF_NO_CELL;
}

/* Clamped block bounds around the cell of (x, y, z), half-width w. */
typedef struct {
  int x0, x1, y0, y1, z0, z1;
} sf_block;

inline sf_block sf_block_around(float x, float y, float z, int w, float gx, float gy, float gz,
                                float inv_cell, uint dim) {
  int cx = (int)sf_cell_coord(x, gx, inv_cell, dim);
  int cy = (int)sf_cell_coord(y, gy, inv_cell, dim);
  int cz = (int)sf_cell_coord(z, gz, inv_cell, dim);
  int top = (int)dim - 1;
  sf_block b;
  b.x0 = max(0, cx - w);
  b.x1 = min(top, cx + w);
  b.y0 = max(0, cy - w);
  b.y1 = min(top, cy + w);
  b.z0 = max(0, cz - w);
  b.z1 = min(top, cz + w);
  return b;
}

/* The cells the box [p - r', p + r'] touches, r' = |r| (1 + 2^-20): r' exceeds r by more than
 * the rounding of the distance test and cell coordinates are monotone in the position, so every
 * q with sf_dist2(p, q) <= r * r lies in them (as Octree::ball, which visits the same cells in
 * the same order: the result equals a scan of the whole block). */
inline sf_block sf_ball_box(float x, float y, float z, float r, float gx, float gy, float gz,
                            float inv_cell, uint dim) {
  float rr = fabs(r) * (1.0f + 9.5367431640625e-07f);
  sf_block b;
  b.x0 = (int)sf_cell_coord(x - rr, gx, inv_cell, dim);
  b.x1 = (int)sf_cell_coord(x + rr, gx, inv_cell, dim);
  b.y0 = (int)sf_cell_coord(y - rr, gy, inv_cell, dim);
  b.y1 = (int)sf_cell_coord(y + rr, gy, inv_cell, dim);
  b.z0 = (int)sf_cell_coord(z - rr, gz, inv_cell, dim);
  b.z1 = (int)sf_cell_coord(z + rr, gz, inv_cell, dim);
  return b;
}

/* for (each non-empty cell of the block, dz outermost, then dy, then dx, ascending) with the
 * slot range [S0, S1) of the cell: SF_FOR_CELL_LIST(*cl, s0, s1) { for (s = s0; s < s1; ++s) ... } */
#define SF_FOR_CELLS(BLK, S0, S1)                                                                \
  for (int sf_cz = (BLK).z0; sf_cz <= (BLK).z1; ++sf_cz)                                         \
    for (int sf_cy = (BLK).y0; sf_cy <= (BLK).y1; ++sf_cy)                                       \
      for (int sf_cx = (BLK).x0; sf_cx <= (BLK).x1; ++sf_cx)                                     \
        for (uint sf_ci = sf_find_cell(cell_key, num_cells,                                      \
                                       sf_morton_encode((uint)sf_cx, (uint)sf_cy, (uint)sf_cz)), \
                  S0 = sf_ci == SF_NO_CELL ? 0u : cell_start[sf_ci],                             \
                  S1 = sf_ci == SF_NO_CELL ? 0u : S0 + cell_count[sf_ci];                        \
             S0 < S1; S0 = S1)

/* The slot ranges of the non-empty cells a ball box touches, in canonical order, looked up once
 * per point and reused by every pass over the ball. A ball box spans at most 3 cells per axis
 * because the host checks r (1 + 2^-20) < the cell edge (the octree's level choice). */
#define SF_MAX_BALL_CELLS 27
typedef struct {
  uint s0[SF_MAX_BALL_CELLS], s1[SF_MAX_BALL_CELLS];
  int n;
} sf_cells;

inline void sf_ball_cells(float x, float y, float z, float r, SF_TREE_ARGS, sf_cells* c) {
  sf_block blk = sf_ball_box(x, y, z, r, grid_min_x, grid_min_y, grid_min_z, grid_inv_cell,
                             grid_dim);
  c->n = 0;
  SF_FOR_CELLS(blk, s0, s1) {
    if (c->n < SF_MAX_BALL_CELLS) {
      c->s0[c->n] = s0;
      c->s1[c->n] = s1;
      ++c->n;
    }
  }
}

/* for (each cell range of an sf_cells list) { for (s = s0; s < s1; ++s) ... } */
#define SF_FOR_CELL_LIST(C, S0, S1) \
  for (int sf_li = 0; sf_li < (C).n; ++sf_li) \
    for (uint S0 = (C).s0[sf_li], S1 = (C).s1[sf_li]; S0 < S1; S0 = S1)

/* PCA of the ball around p (two-pass centred covariance of the offsets q - p): the smallest
 * eigenvector, or ok = 0 when the ball holds fewer than SF_MIN_BALL points. */
inline sf_vec3 sf_pca_normal(sf_vec3 p, const sf_cells* cl, __global const float* px,
                             __global const float* py, __global const float* pz, uint base,
                             float r2, int* ok) {
  uint k = 0;
  sf_vec3 sum = sf_v3(0.0f, 0.0f, 0.0f);
  SF_FOR_CELL_LIST(*cl, s0, s1) {
    for (uint s = s0; s < s1; ++s) {
      sf_vec3 q = sf_v3(px[s - base], py[s - base], pz[s - base]);
      if (sf_dist2(p.x, p.y, p.z, q.x, q.y, q.z) <= r2) {
        ++k;
        sum = sf_add(sum, sf_sub(q, p));
      }
    }
  }
  if (k < SF_MIN_BALL) {
    *ok = 0;
    return sf_v3(0.0f, 0.0f, 1.0f);
  }
  float inv = 1.0f / (float)k;
  sf_vec3 m = sf_scale(sum, inv);
  sf_sym3 M = sf_sym3_zero();
  SF_FOR_CELL_LIST(*cl, s0, s1) {
    for (uint s = s0; s < s1; ++s) {
      sf_vec3 q = sf_v3(px[s - base], py[s - base], pz[s - base]);
      if (sf_dist2(p.x, p.y, p.z, q.x, q.y, q.z) <= r2)
        M = sf_sym3_add_outer(M, sf_sub(sf_sub(q, p), m));
    }
  }
  M = sf_sym3_scale(M, inv);
  sf_eig3 eg = sf_eig_sym3(M);
  *ok = 1;
  return eg.vec[0];
}

#endif /* __OPENCL_VERSION__ */
#endif /* SF_BLOCK_H */
