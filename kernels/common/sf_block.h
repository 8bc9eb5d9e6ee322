/* sf_block.h: device-side walk over the linear octree's cell table (OpenCL C 1.2 only): the
 * non-empty cells of the block around a cell, in the canonical order of Octree::block_cells. */
#ifndef SF_BLOCK_H
#define SF_BLOCK_H
#ifdef __OPENCL_VERSION__

#include "common/sf_geom.h"
#include "common/sf_morton.h"

#define SF_NO_CELL 0xffffffffu

/* The grid and cell table as kernel arguments see them. cell_nbr: 27 entries per cell c, the
 * cell-table index (or SF_NO_CELL) of the cell at offset (dx, dy, dz) in [-1, 1]^3 from c, at
 * c * 27 + (dz + 1) * 9 + (dy + 1) * 3 + (dx + 1): the host's exact lookups, so that a block
 * walk needs one search per point (its home cell) instead of one per cell. cell_dir: for each of
 * the dir_cells cells of a coarser level (key >> dir_shift), the first cell-table index inside
 * it (dir_cells + 1 entries), so that a search covers a few entries, not the whole table. */
#define SF_TREE_ARGS                                                                        \
  float grid_min_x, float grid_min_y, float grid_min_z, float grid_inv_cell, uint grid_dim, \
      __global const ulong *cell_key, __global const uint *cell_start,                      \
      __global const uint *cell_count, uint num_cells, __global const uint *cell_nbr,       \
      __global const uint *cell_dir, uint dir_shift, uint dir_cells
#define SF_TREE_PASS                                                                             \
  grid_min_x, grid_min_y, grid_min_z, grid_inv_cell, grid_dim, cell_key, cell_start, cell_count, \
      num_cells, cell_nbr, cell_dir, dir_shift, dir_cells

/* Index of key in the ascending cell table, or SF_NO_CELL (an exact match, so any search gives
 * the host's answer): a binary search inside the key's coarse cell of the directory. */
inline uint sf_find_cell(__global const ulong* keys, __global const uint* dir, uint shift,
                         uint dir_n, ulong key) {
  ulong c = key >> shift;
  if (c >= (ulong)dir_n) return SF_NO_CELL;
  uint lo = dir[c], hi = dir[c + 1];
  const uint end = hi;
  while (lo < hi) {
    uint mid = lo + (hi - lo) / 2u;
    if (keys[mid] < key)
      lo = mid + 1u;
    else
      hi = mid;
  }
  return (lo < end && keys[lo] == key) ? lo : SF_NO_CELL;
}

/* Clamped block bounds around the cell of (x, y, z), half-width w. */
typedef struct {
  int x0, x1, y0, y1, z0, z1;
  int hx, hy, hz; /* the home cell: the cell of the query position */
} sf_block;

inline sf_block sf_block_around(float x, float y, float z, int w, float gx, float gy, float gz,
                                float inv_cell, uint dim) {
  int cx = (int)sf_cell_coord(x, gx, inv_cell, dim);
  int cy = (int)sf_cell_coord(y, gy, inv_cell, dim);
  int cz = (int)sf_cell_coord(z, gz, inv_cell, dim);
  int top = (int)dim - 1;
  sf_block b;
  b.hx = cx;
  b.hy = cy;
  b.hz = cz;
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
  b.hx = (int)sf_cell_coord(x, gx, inv_cell, dim);
  b.hy = (int)sf_cell_coord(y, gy, inv_cell, dim);
  b.hz = (int)sf_cell_coord(z, gz, inv_cell, dim);
  b.x0 = (int)sf_cell_coord(x - rr, gx, inv_cell, dim);
  b.x1 = (int)sf_cell_coord(x + rr, gx, inv_cell, dim);
  b.y0 = (int)sf_cell_coord(y - rr, gy, inv_cell, dim);
  b.y1 = (int)sf_cell_coord(y + rr, gy, inv_cell, dim);
  b.z0 = (int)sf_cell_coord(z - rr, gz, inv_cell, dim);
  b.z1 = (int)sf_cell_coord(z + rr, gz, inv_cell, dim);
  return b;
}

/* Cell-table index of cell (cx, cy, cz) of a block whose home cell has index home: from the
 * neighbour table within one cell of home, else by search (wider blocks, or no home cell). */
inline uint sf_block_cell(uint home, int cx, int cy, int cz, sf_block b,
                          __global const uint* cell_nbr, __global const ulong* cell_key,
                          __global const uint* cell_dir, uint dir_shift, uint dir_cells) {
  int dx = cx - b.hx, dy = cy - b.hy, dz = cz - b.hz;
  if (home != SF_NO_CELL && dx >= -1 && dx <= 1 && dy >= -1 && dy <= 1 && dz >= -1 && dz <= 1)
    return cell_nbr[(size_t)home * 27u + (uint)((dz + 1) * 9 + (dy + 1) * 3 + (dx + 1))];
  return sf_find_cell(cell_key, cell_dir, dir_shift, dir_cells,
                      sf_morton_encode((uint)cx, (uint)cy, (uint)cz));
}

/* for (each non-empty cell of the block, dz outermost, then dy, then dx, ascending) with the
 * slot range [S0, S1) of the cell: SF_FOR_CELLS(blk, s0, s1) { for (s = s0; s < s1; ++s) ... }
 * Needs cell_key, cell_start, cell_count, cell_nbr, cell_dir, dir_shift and dir_cells in scope. */
#define SF_FOR_CELLS(BLK, S0, S1)                                                                  \
  for (uint sf_home =                                                                              \
                sf_find_cell(cell_key, cell_dir, dir_shift, dir_cells,                             \
                             sf_morton_encode((uint)(BLK).hx, (uint)(BLK).hy, (uint)(BLK).hz)),    \
            sf_once = 1u;                                                                          \
       sf_once; sf_once = 0u)                                                                      \
    for (int sf_cz = (BLK).z0; sf_cz <= (BLK).z1; ++sf_cz)                                         \
      for (int sf_cy = (BLK).y0; sf_cy <= (BLK).y1; ++sf_cy)                                       \
        for (int sf_cx = (BLK).x0; sf_cx <= (BLK).x1; ++sf_cx)                                     \
          for (uint sf_ci = sf_block_cell(sf_home, sf_cx, sf_cy, sf_cz, (BLK), cell_nbr, cell_key, \
                                          cell_dir, dir_shift, dir_cells),                         \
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
  sf_block blk =
      sf_ball_box(x, y, z, r, grid_min_x, grid_min_y, grid_min_z, grid_inv_cell, grid_dim);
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
#define SF_FOR_CELL_LIST(C, S0, S1)           \
  for (int sf_li = 0; sf_li < (C).n; ++sf_li) \
    for (uint S0 = (C).s0[sf_li], S1 = (C).s1[sf_li]; S0 < S1; S0 = S1)

/* Ball members kept in private memory by the first pass of a two-pass sum, so that the second
 * pass reads them back instead of scanning the cells again; a larger ball scans again. */
#ifndef SF_BALL_CACHE
#define SF_BALL_CACHE 96
#endif

/* The ball members of p in the cells of cl: window slots (s - base) of every q with
 * sf_dist2(p, q) <= r2, in canonical order, into ball[0 .. k) when k < SF_BALL_CACHE; returns
 * k, the full count. isolated_skip != 0 also leaves out points flagged SF_FLAG_ISOLATED. The
 * slot is stored unconditionally and k advances by the test's result, so the loop has no
 * branch on the (mostly false, unpredictable) distance test. */
inline uint sf_ball_collect(float x, float y, float z, const sf_cells* cl, __global const float* px,
                            __global const float* py, __global const float* pz, uint base, float r2,
                            int isolated_skip, __global const uchar* flags, uint* ball) {
  uint k = 0;
  SF_FOR_CELL_LIST(*cl, s0, s1) {
    for (uint s = s0; s < s1; ++s) {
      uint ls = s - base;
      int in = sf_dist2(x, y, z, px[ls], py[ls], pz[ls]) <= r2;
      if (isolated_skip) in = in && !(flags[ls] & SF_FLAG_ISOLATED);
      ball[min(k, (uint)SF_BALL_CACHE - 1u)] = ls;
      k += in ? 1u : 0u;
    }
  }
  return k;
}

/* The ball's covariance around p (two-pass centred covariance of the offsets q - p, divided by
 * the count), or ok = 0 (and zero) when the ball holds fewer than SF_MIN_BALL points. */
inline sf_sym3 sf_pca_cov(sf_vec3 p, const sf_cells* cl, __global const float* px,
                          __global const float* py, __global const float* pz, uint base, float r2,
                          int* ok) {
  uint ball[SF_BALL_CACHE];
  uint k = sf_ball_collect(p.x, p.y, p.z, cl, px, py, pz, base, r2, 0, 0, ball);
  if (k < SF_MIN_BALL) {
    *ok = 0;
    return sf_sym3_zero();
  }
  float inv = 1.0f / (float)k;
  sf_vec3 sum = sf_v3(0.0f, 0.0f, 0.0f);
  sf_sym3 M = sf_sym3_zero();
  if (k < SF_BALL_CACHE) { /* both passes over the collected members, in canonical order */
    for (uint j = 0; j < k; ++j) {
      uint ls = ball[j];
      sum = sf_add(sum, sf_sub(sf_v3(px[ls], py[ls], pz[ls]), p));
    }
    sf_vec3 m = sf_scale(sum, inv);
    for (uint j = 0; j < k; ++j) {
      uint ls = ball[j];
      M = sf_sym3_add_outer(M, sf_sub(sf_sub(sf_v3(px[ls], py[ls], pz[ls]), p), m));
    }
  } else { /* a ball larger than the cache: scan the cells twice */
    SF_FOR_CELL_LIST(*cl, s0, s1) {
      for (uint s = s0; s < s1; ++s) {
        sf_vec3 q = sf_v3(px[s - base], py[s - base], pz[s - base]);
        if (sf_dist2(p.x, p.y, p.z, q.x, q.y, q.z) <= r2) sum = sf_add(sum, sf_sub(q, p));
      }
    }
    sf_vec3 m = sf_scale(sum, inv);
    SF_FOR_CELL_LIST(*cl, s0, s1) {
      for (uint s = s0; s < s1; ++s) {
        sf_vec3 q = sf_v3(px[s - base], py[s - base], pz[s - base]);
        if (sf_dist2(p.x, p.y, p.z, q.x, q.y, q.z) <= r2)
          M = sf_sym3_add_outer(M, sf_sub(sf_sub(q, p), m));
      }
    }
  }
  *ok = 1;
  return sf_sym3_scale(M, inv);
}

/* Points per tile of the tiled ball sums: the lanes of a float16. */
#define SF_TILE 16
/* Candidates kept by a tile's first pass (those in some lane's ball) for its second pass; a
 * tile with more scans the cells again. */
#ifndef SF_TILE_LIST
#define SF_TILE_LIST 256
#endif

/* Smallest and largest of 16 floats (finite positions). */
inline float sf_min16(const float* v) {
  float m = v[0];
  for (int l = 1; l < SF_TILE; ++l) m = v[l] < m ? v[l] : m;
  return m;
}
inline float sf_max16(const float* v) {
  float m = v[0];
  for (int l = 1; l < SF_TILE; ++l) m = v[l] > m ? v[l] : m;
  return m;
}

/* A tile: up to 16 points of one octree cell on float16 lanes (lanes n .. 15 repeat point 0),
 * and the cells its walk visits: the union of the lanes' ball boxes (sf_ball_box), whose bounds
 * come from the lanes' extreme positions (rounding and sf_cell_coord are monotone), inside the
 * 3x3x3 block around the home cell that holds every lane's box. Walked in canonical order, it
 * meets each lane's members in that lane's own order; its other candidates fail the lane's
 * distance test. */
typedef struct {
  float16 x, y, z;
  int hx, hy, hz, x0, x1, y0, y1, z0, z1;
} sf_tile;

inline sf_tile sf_tile_load(const uint* ls, uint n, float r, __global const float* px,
                            __global const float* py, __global const float* pz, float gx, float gy,
                            float gz, float inv_cell, uint dim) {
  float tx[SF_TILE], ty[SF_TILE], tz[SF_TILE];
  for (uint l = 0; l < SF_TILE; ++l) {
    uint s = ls[l < n ? l : 0u];
    tx[l] = px[s];
    ty[l] = py[s];
    tz[l] = pz[s];
  }
  sf_tile t;
  t.x = vload16(0, tx);
  t.y = vload16(0, ty);
  t.z = vload16(0, tz);
  const float rr = fabs(r) * (1.0f + 9.5367431640625e-07f); /* as sf_ball_box */
  t.hx = (int)sf_cell_coord(tx[0], gx, inv_cell, dim);
  t.hy = (int)sf_cell_coord(ty[0], gy, inv_cell, dim);
  t.hz = (int)sf_cell_coord(tz[0], gz, inv_cell, dim);
  t.x0 = max(t.hx - 1, (int)sf_cell_coord(sf_min16(tx) - rr, gx, inv_cell, dim));
  t.x1 = min(t.hx + 1, (int)sf_cell_coord(sf_max16(tx) + rr, gx, inv_cell, dim));
  t.y0 = max(t.hy - 1, (int)sf_cell_coord(sf_min16(ty) - rr, gy, inv_cell, dim));
  t.y1 = min(t.hy + 1, (int)sf_cell_coord(sf_max16(ty) + rr, gy, inv_cell, dim));
  t.z0 = max(t.hz - 1, (int)sf_cell_coord(sf_min16(tz) - rr, gz, inv_cell, dim));
  t.z1 = min(t.hz + 1, (int)sf_cell_coord(sf_max16(tz) + rr, gz, inv_cell, dim));
  return t;
}

/* Tile t of a host tile list (three entries per tile: the batch index g0 of its first point, its
 * point count n, its cell-table index home; its points are consecutive) and the window slots of
 * its lanes, ls[l] = g0 + off + l (lanes n .. 15 repeat point 0). */
inline void sf_tile_slots(__global const uint* tiles, uint t, uint off, uint* g0, uint* n,
                          uint* home, uint* ls) {
  *g0 = tiles[3 * t];
  *n = tiles[3 * t + 1];
  *home = tiles[3 * t + 2];
  for (uint l = 0; l < SF_TILE; ++l) ls[l] = *g0 + off + (l < *n ? l : 0u);
}

/* The lanes of tile T whose ball (squared radius r2) holds the point (qx, qy, qz): sf_dist2 of
 * each lane's point and q, lane by lane. */
inline int16 sf_tile_in_ball(const sf_tile* t, float qx, float qy, float qz, float r2) {
  const float16 dx = t->x - qx, dy = t->y - qy, dz = t->z - qz;
  return dx * dx + dy * dy + dz * dz <= r2;
}

/* for (each non-empty cell of tile T's walk, canonical order) with its slot range [S0, S1);
 * NBR: the home cell's 27 entries of cell_nbr. Needs cell_start and cell_count in scope. */
#define SF_FOR_TILE_CELLS(T, NBR, S0, S1)                                             \
  for (int sf_cz = (T).z0; sf_cz <= (T).z1; ++sf_cz)                                  \
    for (int sf_cy = (T).y0; sf_cy <= (T).y1; ++sf_cy)                                \
      for (int sf_cx = (T).x0; sf_cx <= (T).x1; ++sf_cx)                              \
        for (uint sf_ci = (NBR)[(sf_cz - (T).hz + 1) * 9 + (sf_cy - (T).hy + 1) * 3 + \
                                (sf_cx - (T).hx + 1)],                                \
                  S0 = sf_ci == SF_NO_CELL ? 0u : cell_start[sf_ci],                  \
                  S1 = sf_ci == SF_NO_CELL ? 0u : S0 + cell_count[sf_ci];             \
             S0 < S1; S0 = S1)

/* Ball sums of a tile. k: the ball count, (mx, my, mz): the centroid offset m = sum(q - p) / k,
 * a..: the centred covariance sum(((q - p) - m) ((q - p) - m)^T) / k: lane by lane the
 * operations of sf_pca_cov and of the unweighted mcm_moments in the same order, masked terms
 * selected away (never added as zero), so every lane equals the scalar result bit for bit. */
typedef struct {
  int16 k;
  float16 mx, my, mz, a00, a01, a02, a11, a12, a22;
} sf_tile_sums;

/* The six covariance fields of S (a00, a01, a02, a11, a12, a22) as rows of SF_TILE lanes, o[j *
 * SF_TILE + l], for the per-lane output loops. */
inline void sf_tile_store_cov(const sf_tile_sums* s, float* o) {
  vstore16(s->a00, 0, o);
  vstore16(s->a01, 0, o + SF_TILE);
  vstore16(s->a02, 0, o + 2 * SF_TILE);
  vstore16(s->a11, 0, o + 3 * SF_TILE);
  vstore16(s->a12, 0, o + 4 * SF_TILE);
  vstore16(s->a22, 0, o + 5 * SF_TILE);
}

/* a.. += (ex, ey, ez) (ex, ey, ez)^T on the lanes of mask IN, the others kept (select: a masked
 * term is never added as zero). */
#define SF_TILE_ADD_OUTER(IN, EX, EY, EZ)       \
  {                                             \
    a00 = select(a00, a00 + (EX) * (EX), (IN)); \
    a01 = select(a01, a01 + (EX) * (EY), (IN)); \
    a02 = select(a02, a02 + (EX) * (EZ), (IN)); \
    a11 = select(a11, a11 + (EY) * (EY), (IN)); \
    a12 = select(a12, a12 + (EY) * (EZ), (IN)); \
    a22 = select(a22, a22 + (EZ) * (EZ), (IN)); \
  }

/* The second pass's term of candidate slot Q for the lanes whose ball holds it. */
#define SF_TILE_OUTER(Q)                                                                     \
  {                                                                                          \
    const float qx = px[Q], qy = py[Q], qz = pz[Q];                                          \
    const int16 in = sf_tile_in_ball(&tl, qx, qy, qz, r2);                                   \
    const float16 ex = (qx - tl.x) - t.mx, ey = (qy - tl.y) - t.my, ez = (qz - tl.z) - t.mz; \
    SF_TILE_ADD_OUTER(in, ex, ey, ez)                                                        \
  }

/* The tile tl (sf_tile_load) holds points of cell home. */
inline sf_tile_sums sf_tile_ball_sums(const sf_tile tl, uint home, float r2,
                                      __global const float* px, __global const float* py,
                                      __global const float* pz, uint base,
                                      __global const uint* cell_start,
                                      __global const uint* cell_count,
                                      __global const uint* cell_nbr) {
  __global const uint* nbr = cell_nbr + (size_t)home * 27u;
  uint list[SF_TILE_LIST]; /* the candidates in some lane's ball */
  uint nl = 0;
  sf_tile_sums t;
  t.k = (int16)0;
  float16 sx = (float16)0.0f, sy = (float16)0.0f, sz = (float16)0.0f;
  SF_FOR_TILE_CELLS(tl, nbr, s0, s1) {
    for (uint s = s0; s < s1; ++s) {
      const uint q = s - base;
      const float qx = px[q], qy = py[q], qz = pz[q];
      const int16 in = sf_tile_in_ball(&tl, qx, qy, qz, r2);
      if (!sf_any16(in)) continue;
      list[min(nl, (uint)SF_TILE_LIST - 1u)] = q;
      ++nl;
      t.k -= in; /* true is -1 */
      sx = select(sx, sx + (qx - tl.x), in);
      sy = select(sy, sy + (qy - tl.y), in);
      sz = select(sz, sz + (qz - tl.z), in);
    }
  }
  const float16 inv = 1.0f / convert_float16(t.k);
  t.mx = sx * inv;
  t.my = sy * inv;
  t.mz = sz * inv;
  float16 a00 = (float16)0.0f, a01 = a00, a02 = a00, a11 = a00, a12 = a00, a22 = a00;
  if (nl <= SF_TILE_LIST) {
    for (uint j = 0; j < nl; ++j) SF_TILE_OUTER(list[j])
  } else { /* more candidates than the list holds: scan the cells again */
    SF_FOR_TILE_CELLS(tl, nbr, s0, s1) {
      for (uint s = s0; s < s1; ++s) SF_TILE_OUTER(s - base)
    }
  }
  t.a00 = a00 * inv;
  t.a01 = a01 * inv;
  t.a02 = a02 * inv;
  t.a11 = a11 * inv;
  t.a12 = a12 * inv;
  t.a22 = a22 * inv;
  return t;
}
#undef SF_TILE_OUTER

/* The second pass's term of candidate slot Q for the lanes whose ball holds it. */
#define SF_TILE_NORMAL_OUTER(Q)                                                 \
  {                                                                             \
    const float qx = px[Q], qy = py[Q], qz = pz[Q];                             \
    const int16 in = sf_tile_in_ball(&tl, qx, qy, qz, r2);                      \
    const float ux = nx[Q], uy = ny[Q], uz = nz[Q];                             \
    const int16 flip = ux * tnx + uy * tny + uz * tnz < 0.0f;                   \
    const float16 ex = select((float16)ux, (float16)(ux * -1.0f), flip) - c.mx, \
                  ey = select((float16)uy, (float16)(uy * -1.0f), flip) - c.my, \
                  ez = select((float16)uz, (float16)(uz * -1.0f), flip) - c.mz; \
    SF_TILE_ADD_OUTER(in, ex, ey, ez)                                           \
  }

/* Covariance of the neighbour normals of a tile, as frames_moments computes it lane by lane:
 * the members are the ball's points not flagged SF_FLAG_ISOLATED, each normal q flipped to the
 * lane's normal (tnx, tny, tnz) side (sf_normal_facing), k their count, m = sum(q) / k, and
 * the covariance sum((q - m) (q - m)^T) / k in the a.. fields (mx..: m). */
inline sf_tile_sums sf_tile_normal_sums(const sf_tile tl, float16 tnx, float16 tny, float16 tnz,
                                        uint home, float r2, __global const float* px,
                                        __global const float* py, __global const float* pz,
                                        __global const float* nx, __global const float* ny,
                                        __global const float* nz, __global const uchar* flags,
                                        uint base, __global const uint* cell_start,
                                        __global const uint* cell_count,
                                        __global const uint* cell_nbr) {
  __global const uint* nbr = cell_nbr + (size_t)home * 27u;
  uint list[SF_TILE_LIST]; /* the candidates in some lane's ball */
  uint nl = 0;
  sf_tile_sums c;
  c.k = (int16)0;
  float16 sx = (float16)0.0f, sy = (float16)0.0f, sz = (float16)0.0f;
  SF_FOR_TILE_CELLS(tl, nbr, s0, s1) {
    for (uint s = s0; s < s1; ++s) {
      const uint q = s - base;
      if (flags[q] & SF_FLAG_ISOLATED) continue;
      const float qx = px[q], qy = py[q], qz = pz[q];
      const int16 in = sf_tile_in_ball(&tl, qx, qy, qz, r2);
      if (!sf_any16(in)) continue;
      list[min(nl, (uint)SF_TILE_LIST - 1u)] = q;
      ++nl;
      c.k -= in;
      /* sf_normal_facing: sf_dot(q, n) < 0 flips q by sf_scale(q, -1) */
      const float ux = nx[q], uy = ny[q], uz = nz[q];
      const int16 flip = ux * tnx + uy * tny + uz * tnz < 0.0f;
      sx = select(sx, sx + select((float16)ux, (float16)(ux * -1.0f), flip), in);
      sy = select(sy, sy + select((float16)uy, (float16)(uy * -1.0f), flip), in);
      sz = select(sz, sz + select((float16)uz, (float16)(uz * -1.0f), flip), in);
    }
  }
  const float16 inv = 1.0f / convert_float16(c.k);
  c.mx = sx * inv;
  c.my = sy * inv;
  c.mz = sz * inv;
  float16 a00 = (float16)0.0f, a01 = a00, a02 = a00, a11 = a00, a12 = a00, a22 = a00;
  if (nl <= SF_TILE_LIST) {
    for (uint j = 0; j < nl; ++j) SF_TILE_NORMAL_OUTER(list[j])
  } else { /* more candidates than the list holds: scan the cells again */
    SF_FOR_TILE_CELLS(tl, nbr, s0, s1) {
      for (uint s = s0; s < s1; ++s) {
        const uint q = s - base;
        if (flags[q] & SF_FLAG_ISOLATED) continue;
        SF_TILE_NORMAL_OUTER(q)
      }
    }
  }
  c.a00 = a00 * inv;
  c.a01 = a01 * inv;
  c.a02 = a02 * inv;
  c.a11 = a11 * inv;
  c.a12 = a12 * inv;
  c.a22 = a22 * inv;
  return c;
}
#undef SF_TILE_NORMAL_OUTER

/* PCA normal of the ball around p: the smallest eigenvector of sf_pca_cov, or (0, 0, 1) and
 * ok = 0 when the ball holds fewer than SF_MIN_BALL points. */
inline sf_vec3 sf_pca_normal(sf_vec3 p, const sf_cells* cl, __global const float* px,
                             __global const float* py, __global const float* pz, uint base,
                             float r2, int* ok) {
  sf_sym3 M = sf_pca_cov(p, cl, px, py, pz, base, r2, ok);
  if (!*ok) return sf_v3(0.0f, 0.0f, 1.0f);
  return sf_eig_sym3(M).vec[0];
}

/* Symmetric matrices stored six planes apart: m[j * stride + i], j = 0..5 for a00, a01, a02,
 * a11, a12, a22 (stride a multiple of 16, the padding zero). */
inline void sf_store_sym3(__global float* m, uint stride, uint i, sf_sym3 a) {
  m[i] = a.a00;
  m[(size_t)stride + i] = a.a01;
  m[(size_t)2 * stride + i] = a.a02;
  m[(size_t)3 * stride + i] = a.a11;
  m[(size_t)4 * stride + i] = a.a12;
  m[(size_t)5 * stride + i] = a.a22;
}

inline sf_sym3 sf_load_sym3(__global const float* m, uint stride, uint i) {
  sf_sym3 a;
  a.a00 = m[i];
  a.a01 = m[(size_t)stride + i];
  a.a02 = m[(size_t)2 * stride + i];
  a.a11 = m[(size_t)3 * stride + i];
  a.a12 = m[(size_t)4 * stride + i];
  a.a22 = m[(size_t)5 * stride + i];
  return a;
}

/* The eigen-decompositions of the 16 matrices i0 .. i0 + 15 of sf_store_sym3's layout, solved on
 * float16 lanes (the scalar operations lane by lane: e[l] is sf_eig_sym3 of matrix i0 + l). */
inline void sf_eig16(__global const float* m, uint stride, uint i0, sf_eig3* e) {
  float16 o[12];
  sf_eig_sym3_raw_f16(
      vload16(0, m + i0), vload16(0, m + (size_t)stride + i0),
      vload16(0, m + (size_t)2 * stride + i0), vload16(0, m + (size_t)3 * stride + i0),
      vload16(0, m + (size_t)4 * stride + i0), vload16(0, m + (size_t)5 * stride + i0), o);
  float t[12][16];
  for (int k = 0; k < 12; ++k) vstore16(o[k], 0, t[k]);
  for (int l = 0; l < 16; ++l) {
    for (int k = 0; k < 3; ++k) {
      e[l].val[k] = t[k][l];
      e[l].vec[k] = sf_v3(t[3 + 3 * k][l], t[4 + 3 * k][l], t[5 + 3 * k][l]);
    }
  }
}

#endif /* __OPENCL_VERSION__ */
#endif /* SF_BLOCK_H */
