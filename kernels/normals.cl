/* normals.cl: oriented PCA normals of the smooth cloud (ALGORITHM.md section 3). */
#pragma OPENCL FP_CONTRACT OFF
#include "common/sf_morton.h"
#include "common/sf_geom.h"
#include "common/sf_block.h"

#ifndef WG_SIZE
#define WG_SIZE 64
#endif

/* Orientation modes, as the host passes them. */
#define SF_ORIENT_AWAY 0   /* ref = p_S - point */
#define SF_ORIENT_TOWARD 1 /* ref = point - p_S */
#define SF_ORIENT_INPUT 2  /* ref = input normal */

__kernel void normals(uint first, uint count, uint base, __global const float *px,
                      __global const float *py, __global const float *pz, SF_TREE_ARGS,
                      float r, int mode, float ox, float oy, float oz,
                      __global const float *inx, __global const float *iny,
                      __global const float *inz, __global float *nx, __global float *ny,
                      __global float *nz, __global uchar *flags) {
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
    flags[g] = (uchar)(flags[g] | SF_FLAG_ISOLATED);
  } else {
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

