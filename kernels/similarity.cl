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
#define sf_intT int16
#define sf_expT sf_exp16
#define sf_vloadT vload16
#define sf_vstoreT vstore16
#elif SF_SIM_TILE == 8
#define sf_floatT float8
#define sf_intT int8
#define sf_expT sf_exp8
#define sf_vloadT vload8
#define sf_vstoreT vstore8
#else
#error "SF_SIM_TILE must be 8 or 16"
#endif

/* Smallest and largest lane of an int vector, in one pass over its lanes. */
inline void sf_lane_span(sf_intT v, int* lo, int* hi) {
  int a[SF_SIM_TILE];
  sf_vstoreT(v, 0, a);
  *lo = *hi = a[0];
  for (int l = 1; l < SF_SIM_TILE; ++l) {
    *lo = min(*lo, a[l]);
    *hi = max(*hi, a[l]);
  }
}

/* The weight W of candidate Q on every lane: w = sf_exp(-((d2 / nodes) / sigma^2)), d2 over the
 * nodes in order (d2 = d2 + e * e, no contraction), the reference's operations lane by lane. */
#define SF_SIM_WEIGHT(Q, W)                                 \
  sf_floatT W;                                              \
  {                                                         \
    __global const float* q_ = desc + (size_t)(Q)*SF_NODES; \
    sf_floatT d2_ = (sf_floatT)(0.0f);                      \
    _Pragma("unroll") for (int k = 0; k < SF_NODES; ++k) {  \
      const sf_floatT e_ = P[k] - q_[k];                    \
      d2_ = d2_ + e_ * e_;                                  \
    }                                                       \
    W = sf_expT(-((d2_ * inv_nodes) * inv_sigma2));         \
  }

/* The weight W as the products h * W see it, WP, and the candidate's heights hxq, hyq, hzq. A
 * product of a lane with W < 2^-100 and |h| < 1 is below 2^-100, under half an ulp of any sum of
 * magnitude >= 2^-74 (2^-98): where all three of the lane's sums are that large, the product
 * cannot change them and WP is 0 instead (h * 0 = +-0, x + +-0 = x for x != 0), so that no
 * product is a denormal (microcode assists on x86, a few times slower). Elsewhere WP = W. */
#define SF_SIM_PRODUCT_WEIGHT(Q, W, WP)                                       \
  const float hxq = hx[Q], hyq = hy[Q], hzq = hz[Q];                          \
  sf_floatT WP = W;                                                           \
  if (fmax(fabs(hxq), fmax(fabs(hyq), fabs(hzq))) < 1.0f) {                   \
    const sf_floatT amin_ = fmin(fabs(ax), fmin(fabs(ay), fabs(az)));         \
    WP = select(W, (sf_floatT)(0.0f), (W < 0x1p-100f) & (amin_ >= 0x1p-74f)); \
  }

#ifdef SF_SELF_WEIGHT
/* SF_SELF_WEIGHT (a float literal, defined when self_weight > 0): the lane whose own point is
 * candidate Q takes it with W = WP = 0 (sums + 0 = sums: as if skipped), and it is added after the
 * walk with weight SF_SELF_WEIGHT x wmax, the lane's largest other weight among its candidates
 * (mask M), or 1 if that is 0, as the reference. */
#if SF_SIM_TILE == 16
#define SF_LANE_IDS (int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)
#else
#define SF_LANE_IDS (int8)(0, 1, 2, 3, 4, 5, 6, 7)
#endif
#define SF_SIM_SELF(Q, W, WP, M)                                        \
  {                                                                     \
    const sf_intT self_ = (sf_intT)((int)(Q) - (int)l0) == SF_LANE_IDS; \
    wmax = select(wmax, W, (W > wmax) & ~self_ & (M));                  \
    W = select(W, (sf_floatT)(0.0f), self_);                            \
    WP = select(WP, (sf_floatT)(0.0f), self_);                          \
  }
#else
#define SF_SIM_SELF(Q, W, WP, M)
#endif

/* One work-item per tile: up to SF_SIM_TILE consecutive points whose cells lie in a box of at most
 * 2 cells per axis (most tiles: points of one cell). The tile walks the union of its lanes'
 * candidate blocks once, in canonical order (dz, then dy, then dx, ascending); a lane takes the
 * cells of its own block, which it so meets in its own block's order, and skips the others. Per
 * candidate, the candidate's descriptor row is broadcast against the tile's own descriptors (node k
 * of the lanes' points in P[k]), so each lane does the scalar reference's operations in its order,
 * bit for bit (sf_expT: sf_exp lane by lane). An isolated candidate is skipped by every lane at
 * once. tiles: three entries per tile, the batch index of its first point, its point count and the
 * cell-table index of its first point's cell; batch point g is window slot g + off (off = first -
 * base), cell slots s are window slots s - base. */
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
  const uint g0 = tiles[3 * t], n = tiles[3 * t + 1], home = tiles[3 * t + 2];
  const uint l0 = g0 + off; /* window slot of the tile's first point */
  /* The tile's descriptors and cells; lanes n.. repeat the first point (their results unused). */
  sf_floatT P[SF_NODES];
  sf_intT lx, ly, lz;
  {
    float tmp[SF_NODES][SF_SIM_TILE];
    int cx[SF_SIM_TILE], cy[SF_SIM_TILE], cz[SF_SIM_TILE];
    for (uint l = 0; l < SF_SIM_TILE; ++l) {
      const uint li = l0 + (l < n ? l : 0u);
      for (int k = 0; k < SF_NODES; ++k) tmp[k][l] = desc[(size_t)li * SF_NODES + k];
      cx[l] = (int)sf_cell_coord(sx[li], grid_min_x, grid_inv_cell, grid_dim);
      cy[l] = (int)sf_cell_coord(sy[li], grid_min_y, grid_inv_cell, grid_dim);
      cz[l] = (int)sf_cell_coord(sz[li], grid_min_z, grid_inv_cell, grid_dim);
    }
    for (int k = 0; k < SF_NODES; ++k) P[k] = sf_vloadT(0, tmp[k]);
    lx = sf_vloadT(0, cx);
    ly = sf_vloadT(0, cy);
    lz = sf_vloadT(0, cz);
  }
  /* The union of the lanes' blocks (sf_block_around of each lane, clamped to the grid). */
  const int top = (int)grid_dim - 1;
  sf_block ub;
  ub.hx = lx.s0;
  ub.hy = ly.s0;
  ub.hz = lz.s0;
  int lo, hi;
  sf_lane_span(lx, &lo, &hi);
  ub.x0 = max(0, lo - search);
  ub.x1 = min(top, hi + search);
  sf_lane_span(ly, &lo, &hi);
  ub.y0 = max(0, lo - search);
  ub.y1 = min(top, hi + search);
  sf_lane_span(lz, &lo, &hi);
  ub.z0 = max(0, lo - search);
  ub.z1 = min(top, hi + search);
  const float inv_nodes = 1.0f / (float)SF_NODES;
  sf_floatT ws = (sf_floatT)(0.0f);
  sf_floatT ax = ws, ay = ws, az = ws;
  sf_intT nc = (sf_intT)(0);
#ifdef SF_SELF_WEIGHT
  sf_floatT wmax = ws;
#endif
  for (int cz = ub.z0; cz <= ub.z1; ++cz) {
    const sf_intT mz = (lz >= cz - search) & (lz <= cz + search);
    if (!any(mz)) continue;
    for (int cy = ub.y0; cy <= ub.y1; ++cy) {
      const sf_intT myz = mz & (ly >= cy - search) & (ly <= cy + search);
      if (!any(myz)) continue;
      for (int cx = ub.x0; cx <= ub.x1; ++cx) {
        const sf_intT m = myz & (lx >= cx - search) & (lx <= cx + search);
        if (!any(m)) continue;
        const uint ci =
            sf_block_cell(home, cx, cy, cz, ub, cell_nbr, cell_key, cell_dir, dir_shift, dir_cells);
        if (ci == SF_NO_CELL) continue;
        const uint s0 = cell_start[ci], s1 = s0 + cell_count[ci];
        if (all(m)) {
          for (uint s = s0; s < s1; ++s) {
            const uint q = s - base;
            if (flags[q] & SF_FLAG_ISOLATED) continue;
            SF_SIM_WEIGHT(q, w)
            SF_SIM_PRODUCT_WEIGHT(q, w, wp)
            SF_SIM_SELF(q, w, wp, m)
            ws = ws + w;
            ax = ax + hxq * wp;
            ay = ay + hyq * wp;
            az = az + hzq * wp;
            nc = nc + 1;
          }
        } else {
          for (uint s = s0; s < s1; ++s) {
            const uint q = s - base;
            if (flags[q] & SF_FLAG_ISOLATED) continue;
            SF_SIM_WEIGHT(q, w)
            SF_SIM_PRODUCT_WEIGHT(q, w, wp)
            SF_SIM_SELF(q, w, wp, m)
            ws = select(ws, ws + w, m);
            ax = select(ax, ax + hxq * wp, m);
            ay = select(ay, ay + hyq * wp, m);
            az = select(az, az + hzq * wp, m);
            nc = nc - m; /* true is -1 */
          }
        }
      }
    }
  }
  float tws[SF_SIM_TILE], tax[SF_SIM_TILE], tay[SF_SIM_TILE], taz[SF_SIM_TILE];
  int tnc[SF_SIM_TILE];
  sf_vstoreT(ws, 0, tws);
  sf_vstoreT(ax, 0, tax);
  sf_vstoreT(ay, 0, tay);
  sf_vstoreT(az, 0, taz);
  sf_vstoreT(nc, 0, tnc);
#ifdef SF_SELF_WEIGHT
  float twm[SF_SIM_TILE];
  sf_vstoreT(wmax, 0, twm);
#endif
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
#ifdef SF_SELF_WEIGHT
    {
      const float w = twm[l] > 0.0f ? SF_SELF_WEIGHT * twm[l] : 1.0f;
      tws[l] = tws[l] + w;
      tax[l] = tax[l] + hx[li] * w;
      tay[l] = tay[l] + hy[li] * w;
      taz[l] = taz[l] + hz[li] * w;
    }
#endif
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
    ncand_out[g] = (uint)tnc[l];
  }
}
