/* bilateral.cl: one step of the bilateral point filter on ball neighbourhoods (ALGORITHM.md
 * section 7): move along the PCA normal by the weighted mean normal offset. sides != 0: the
 * weighted mean leaves out the neighbours whose input normal (inx, iny, inz, read at the window
 * slots as px) points against the point's own, <in_p, in_q> <= 0 (the point itself counts),
 * unless fewer than 1 / SF_SIDE_TRUST of the others agree with it (a flipped normal: the whole
 * ball then counts); both sums run in ball order. sides == 0 reads no normal (any buffer). */
#pragma OPENCL FP_CONTRACT OFF
#include "common/sf_block.h"
#include "common/sf_geom.h"
#include "common/sf_morton.h"

#ifndef WG_SIZE
#define WG_SIZE 64
#endif

__kernel void bilateral_step(uint first, uint count, uint base, __global const float* px,
                             __global const float* py, __global const float* pz, SF_TREE_ARGS,
                             float r, float inv2d, float inv2n, int sides,
                             __global const float* inx, __global const float* iny,
                             __global const float* inz, __global float* ox, __global float* oy,
                             __global float* oz, __global uchar* flags) {
  uint g = get_global_id(0);
  if (g >= count) return;
  const float r2 = r * r; /* as the host computes it */
  uint i = first + g;
  sf_vec3 p = sf_v3(px[i - base], py[i - base], pz[i - base]);
  sf_cells cl;
  sf_ball_cells(p.x, p.y, p.z, r, SF_TREE_PASS, &cl);
  int ok = 0;
  sf_vec3 n = sf_pca_normal(p, &cl, px, py, pz, base, r2, &ok);
  if (!ok) {
    ox[g] = p.x;
    oy[g] = p.y;
    oz[g] = p.z;
    flags[g] = (uchar)(flags[g] | SF_FLAG_BILATERAL);
    return;
  }
  const sf_vec3 side =
      sides ? sf_v3(inx[i - base], iny[i - base], inz[i - base]) : sf_v3(0.0f, 0.0f, 0.0f);
  float ws = 0.0f, acc = 0.0f, tws = 0.0f, tacc = 0.0f;
  uint k = 0, agree = 0;
  SF_FOR_CELL_LIST(cl, s0, s1) {
    for (uint s = s0; s < s1; ++s) {
      sf_vec3 q = sf_v3(px[s - base], py[s - base], pz[s - base]);
      if (!(sf_dist2(p.x, p.y, p.z, q.x, q.y, q.z) <= r2)) continue;
      sf_vec3 d = sf_sub(q, p);
      float dd2 = sf_dot(d, d);
      float dn = sf_dot(n, d);
      float w = SF_EXP(-(dd2 * inv2d)) * SF_EXP(-(dn * dn * inv2n));
      ws = ws + w;
      acc = acc + w * dn;
      ++k;
      if (!sides) continue;
      const int same =
          s != i && sf_dot(side, sf_v3(inx[s - base], iny[s - base], inz[s - base])) > 0.0f;
      agree += same ? 1u : 0u;
      if (same || s == i) {
        tws = tws + w;
        tacc = tacc + w * dn;
      }
    }
  }
  const int trusted = sides && SF_SIDE_TRUST * agree >= k - 1u;
  sf_vec3 o = sf_add(p, sf_scale(n, trusted ? tacc / tws : acc / ws));
  ox[g] = o.x;
  oy[g] = o.y;
  oz[g] = o.z;
}

/* bilateral_step for a tile of up to 16 points of one cell per work-item, lane by lane the
 * operations of bilateral_step in its order (same bits): the ball PCA by sf_tile_ball_sums,
 * the normal by the float16 solver, then the weighted normal offset over the tile's walk
 * (sf_exp16: sf_exp lane by lane; a term outside a lane's ball selected away). tiles: three
 * entries per tile, the batch index of its first point (its points are consecutive), its point
 * count and its cell-table index; points at window slot g + off (off = first - base). */
__kernel void bilateral_step_tiles(uint ntiles, __global const uint* tiles, uint off, uint base,
                                   __global const float* px, __global const float* py,
                                   __global const float* pz, SF_TREE_ARGS, float r, float inv2d,
                                   float inv2n, int sides, __global const float* inx,
                                   __global const float* iny, __global const float* inz,
                                   __global float* ox, __global float* oy, __global float* oz,
                                   __global uchar* flags) {
  uint t = get_global_id(0);
  if (t >= ntiles) return;
  const float r2 = r * r; /* as the host computes it */
  uint g0, n, home, ls[SF_TILE];
  sf_tile_slots(tiles, t, off, &g0, &n, &home, ls);
  const sf_tile tl = sf_tile_load(ls, n, r, px, py, pz, grid_min_x, grid_min_y, grid_min_z,
                                  grid_inv_cell, grid_dim);
  /* the tile is loaded once, for the plane fit and the weighted pass */
  sf_tile_sums b =
      sf_tile_ball_sums(tl, home, r2, px, py, pz, base, cell_start, cell_count, cell_nbr);
  float16 e[12];
  sf_eig_sym3_raw_f16(b.a00, b.a01, b.a02, b.a11, b.a12, b.a22, e);
  const float16 nx = e[3], ny = e[4], nz = e[5]; /* sf_eig_sym3(M).vec[0] */
  __global const uint* nbr = cell_nbr + (size_t)home * 27u;
  /* sides: the lanes' input normals and window slots (lane l's own point always counts) */
  float snx[SF_TILE], sny[SF_TILE], snz[SF_TILE];
  for (uint l = 0; l < SF_TILE; ++l) {
    snx[l] = sides ? inx[ls[l]] : 0.0f;
    sny[l] = sides ? iny[ls[l]] : 0.0f;
    snz[l] = sides ? inz[ls[l]] : 0.0f;
  }
  const float16 sx = vload16(0, snx), sy = vload16(0, sny), sz = vload16(0, snz);
  const uint16 own = vload16(0, ls);
  float16 ws = (float16)0.0f, acc = (float16)0.0f, tws = ws, tacc = ws;
  int16 agree = (int16)0;
  SF_FOR_TILE_CELLS(tl, nbr, s0, s1) {
    for (uint s = s0; s < s1; ++s) {
      const uint q = s - base;
      const float qx = px[q], qy = py[q], qz = pz[q];
      const int16 in = sf_tile_in_ball(&tl, qx, qy, qz, r2);
      if (!sf_any16(in)) continue;
      const float16 ex = qx - tl.x, ey = qy - tl.y, ez = qz - tl.z; /* d = q - p */
      const float16 dd2 = ex * ex + ey * ey + ez * ez;
      const float16 dn = nx * ex + ny * ey + nz * ez;
      const float16 w = sf_exp16(-(dd2 * inv2d)) * sf_exp16(-(dn * dn * inv2n));
      ws = select(ws, ws + w, in);
      acc = select(acc, acc + w * dn, in);
      if (!sides) continue;
      /* sf_dot(in_p, in_q) > 0 lane by lane, q not the lane's own point */
      const int16 self = own == q;
      const int16 same = in & (sx * inx[q] + sy * iny[q] + sz * inz[q] > 0.0f) & ~self;
      agree -= same; /* true is -1 */
      const int16 side = same | (in & self);
      tws = select(tws, tws + w, side);
      tacc = select(tacc, tacc + w * dn, side);
    }
  }
  /* b.k: the ball count, the point itself included */
  const int16 trusted = sides ? (int16)SF_SIDE_TRUST * agree >= b.k - (int16)1 : (int16)0;
  const float16 f = select(acc / ws, tacc / tws, trusted);
  float o[3][SF_TILE];
  int k[SF_TILE];
  vstore16(tl.x + nx * f, 0, o[0]);
  vstore16(tl.y + ny * f, 0, o[1]);
  vstore16(tl.z + nz * f, 0, o[2]);
  vstore16(b.k, 0, k);
  for (uint l = 0; l < n; ++l) {
    const uint g = g0 + l;
    const int ok = (uint)k[l] >= SF_MIN_BALL;
    ox[g] = ok ? o[0][l] : px[ls[l]];
    oy[g] = ok ? o[1][l] : py[ls[l]];
    oz[g] = ok ? o[2][l] : pz[ls[l]];
    if (!ok) flags[g] = (uchar)(flags[g] | SF_FLAG_BILATERAL);
  }
}
