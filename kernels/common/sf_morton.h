/* sf_morton.h: Morton keys, cell coordinates and squared distances shared by host (C++17) and
 * kernels (OpenCL C 1.2). */
#ifndef SF_MORTON_H
#define SF_MORTON_H

/* Plain C subset only: this file is compiled as C++17 by the host and embedded into OpenCL C
 * 1.2 kernels, and both must produce the same bits. Every operation below is a single IEEE
 * float add/sub/mul (correctly rounded in both languages) or integer arithmetic. */
#ifdef __OPENCL_VERSION__
#pragma OPENCL FP_CONTRACT OFF
#define SF_INLINE inline
typedef uint sf_uint;
typedef ulong sf_ulong;
#define SF_U64(c) c##UL
#else
#include <stdint.h>
#define SF_INLINE static inline
typedef uint32_t sf_uint;
typedef uint64_t sf_ulong;
#define SF_U64(c) UINT64_C(c)
#endif

/* Bits per axis of a Morton key; keys use the low 3 * SF_MORTON_BITS = 63 bits. */
#define SF_MORTON_BITS 21
#define SF_MORTON_MAX_LEVEL 21
#define SF_MORTON_AXIS_MASK 0x1fffffu

/* Spread the low 21 bits of v so that bit i lands on bit 3i. */
SF_INLINE sf_ulong sf_morton_spread(sf_uint v) {
  sf_ulong x = (sf_ulong)(v & SF_MORTON_AXIS_MASK);
  x = (x | (x << 32)) & SF_U64(0x001f00000000ffff);
  x = (x | (x << 16)) & SF_U64(0x001f0000ff0000ff);
  x = (x | (x << 8)) & SF_U64(0x100f00f00f00f00f);
  x = (x | (x << 4)) & SF_U64(0x10c30c30c30c30c3);
  x = (x | (x << 2)) & SF_U64(0x1249249249249249);
  return x;
}

/* Inverse of sf_morton_spread: gather bits 0, 3, 6, ... into the low 21 bits. */
SF_INLINE sf_uint sf_morton_compact(sf_ulong x) {
  x &= SF_U64(0x1249249249249249);
  x = (x ^ (x >> 2)) & SF_U64(0x10c30c30c30c30c3);
  x = (x ^ (x >> 4)) & SF_U64(0x100f00f00f00f00f);
  x = (x ^ (x >> 8)) & SF_U64(0x001f0000ff0000ff);
  x = (x ^ (x >> 16)) & SF_U64(0x001f00000000ffff);
  x = (x ^ (x >> 32)) & SF_U64(0x00000000001fffff);
  return (sf_uint)x;
}

/* Key of cell (cx, cy, cz): x on bits 0, 3, ..., y on bits 1, 4, ..., z on bits 2, 5, ... */
SF_INLINE sf_ulong sf_morton_encode(sf_uint cx, sf_uint cy, sf_uint cz) {
  return sf_morton_spread(cx) | (sf_morton_spread(cy) << 1) | (sf_morton_spread(cz) << 2);
}

SF_INLINE sf_uint sf_morton_decode_x(sf_ulong key) {
  return sf_morton_compact(key);
}
SF_INLINE sf_uint sf_morton_decode_y(sf_ulong key) {
  return sf_morton_compact(key >> 1);
}
SF_INLINE sf_uint sf_morton_decode_z(sf_ulong key) {
  return sf_morton_compact(key >> 2);
}

/* Cell coordinate of p along one axis: floor((p - min) * inv_cell) clamped to [0, dim - 1].
 * Negative values, -inf and NaN give 0; values at or past the top (and +inf) give dim - 1.
 * dim is a power of two <= 2^21, so (float)dim is exact. */
SF_INLINE sf_uint sf_cell_coord(float p, float min, float inv_cell, sf_uint dim) {
  const float t = (p - min) * inv_cell;
  if (!(t >= 1.0f)) return 0u; /* also catches NaN */
  if (t >= (float)dim) return dim - 1u;
  return (sf_uint)t; /* t >= 1: truncation is floor */
}

/* Squared distance, always evaluated as ((dx*dx + dy*dy) + dz*dz) with no contraction. */
SF_INLINE float sf_dist2(float ax, float ay, float az, float bx, float by, float bz) {
  const float dx = ax - bx;
  const float dy = ay - by;
  const float dz = az - bz;
  return dx * dx + dy * dy + dz * dz;
}

#endif /* SF_MORTON_H */
