/* bilateral.cl: one step of the bilateral point filter on ball neighbourhoods (ALGORITHM.md
 * section 7): move along the PCA normal by the weighted mean normal offset. */
#pragma OPENCL FP_CONTRACT OFF
#include "common/sf_morton.h"
#include "common/sf_geom.h"
#include "common/sf_block.h"

#ifndef WG_SIZE
#define WG_SIZE 64
#endif

__kernel void bilateral_step(uint first, uint count, uint base, __global const float *px,
                             __global const float *py, __global const float *pz, SF_TREE_ARGS,
                             float r, float inv2d, float inv2n,
                             __global float *ox, __global float *oy, __global float *oz,
                             __global uchar *flags) {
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
  float ws = 0.0f, acc = 0.0f;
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
    }
  }
  sf_vec3 o = sf_add(p, sf_scale(n, acc / ws));
  ox[g] = o.x;
  oy[g] = o.y;
  oz[g] = o.z;
}
