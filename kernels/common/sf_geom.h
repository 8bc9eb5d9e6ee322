/* sf_geom.h: float32 vector helpers, the symmetric 3x3 eigen solver and the per-point formulas of
 * the filter, in the C subset that compiles both as C++17 and as OpenCL C 1.2. */
#ifndef SF_GEOM_H
#define SF_GEOM_H

/* Every expression here is evaluated left to right, one rounding per operation: host builds use
 * -std=c++17 (no FP contraction), kernels must say `#pragma OPENCL FP_CONTRACT OFF` and should be
 * built with -cl-fp32-correctly-rounded-divide-sqrt so that / and sqrt round as on the host. */

#ifdef __OPENCL_VERSION__
#ifndef SF_INLINE
#define SF_INLINE inline
#endif
#define SF_SQRT(x) sqrt(x)
#define SF_FABS(x) fabs(x)
#define SF_INF INFINITY
#define SF_AS_FLOAT(i) as_float(i)
/* any(v) of an int16 mask; clang's vector reduction keeps it in a mask register where some
 * OpenCL libraries test the lanes one by one. */
#if defined(__clang__) && defined(__has_builtin)
#if __has_builtin(__builtin_reduce_or)
#define sf_any16(v) (__builtin_reduce_or(v) != 0)
#endif
#endif
#ifndef sf_any16
#define sf_any16(v) any(v)
#endif
#else
#include <math.h>
#include <string.h>
#ifndef SF_INLINE
#define SF_INLINE static inline
#endif
#define SF_SQRT(x) sqrtf(x)
#define SF_FABS(x) fabsf(x)
#define SF_INF HUGE_VALF
SF_INLINE float sf_as_float(int i) {
  float f;
  memcpy(&f, &i, sizeof f);
  return f;
}
#define SF_AS_FLOAT(i) sf_as_float(i)
#endif

/* exp(x) from + - * and exact operations only (integer rounding, power-of-two scaling), so that
 * host and device round it identically: OpenCL's exp() may differ from the host's expf() by up
 * to 3 ulp, and a filter's second pass amplifies any difference at ball boundaries
 * (bench/RESULTS_opencl.md). Cody-Waite reduction x = k ln2 + t, |t| <= ln2 / 2 (ln2_hi has 9
 * significant bits, so k ln2_hi is exact), then the degree-7 Taylor polynomial of e^t
 * (truncation 5e-9 relative) by Horner: within 2 ulp of exp. Results below FLT_MIN become 0
 * (x < -87: no denormals, which some devices flush), x > 88 gives +inf (the filter only takes
 * exp of x <= 0), NaN stays NaN. */
SF_INLINE float sf_exp(float x) {
  float xc = x >= -87.0f ? x : -87.0f; /* clamped (NaN too) so that the conversion is defined; */
  xc = xc > 88.0f ? 88.0f : xc;        /* selects, not branches: vectorises on a device */
  float y = xc * 1.44269504f + 0.5f;
  int ki = (int)y; /* truncation; floor for y < 0 below */
  ki = (float)ki > y ? ki - 1 : ki;
  float k = (float)ki;
  float t = (xc - k * 0.693359375f) - k * -2.12194440e-4f;
  float t2 = t * t; /* Estrin's scheme: a shorter dependency chain than Horner */
  float p01 = 1.0f + t;
  float p23 = 0.5f + t * 1.66666667e-1f;
  float p45 = 4.16666667e-2f + t * 8.33333333e-3f;
  float p67 = 1.38888889e-3f + t * 1.98412698e-4f;
  float p = (p01 + t2 * p23) + (t2 * t2) * (p45 + t2 * p67);
  float e = p * SF_AS_FLOAT((ki + 127) << 23); /* 2^k, k in [-126, 127]: a normal float */
  return x >= -87.0f ? (x > 88.0f ? SF_INF : e) : (x < 0.0f ? 0.0f : x);
}
#define SF_EXP(x) sf_exp(x)

#ifdef __OPENCL_VERSION__
/* sf_exp on float8 / float16 lanes: the same operations, lane by lane, so each lane is sf_exp's
 * result bit for bit (keep the three in step). */
#define SF_EXP_VEC(N)                                                 \
  inline float##N sf_exp##N(float##N x) {                             \
    float##N xc = x >= -87.0f ? x : (float##N)(-87.0f);               \
    xc = xc > 88.0f ? (float##N)(88.0f) : xc;                         \
    float##N y = xc * 1.44269504f + 0.5f;                             \
    int##N ki = convert_int##N##_rtz(y);                              \
    ki = convert_float##N(ki) > y ? ki - 1 : ki;                      \
    float##N k = convert_float##N(ki);                                \
    float##N t = (xc - k * 0.693359375f) - k * -2.12194440e-4f;       \
    float##N t2 = t * t;                                              \
    float##N p01 = 1.0f + t;                                          \
    float##N p23 = 0.5f + t * 1.66666667e-1f;                         \
    float##N p45 = 4.16666667e-2f + t * 8.33333333e-3f;               \
    float##N p67 = 1.38888889e-3f + t * 1.98412698e-4f;               \
    float##N p = (p01 + t2 * p23) + (t2 * t2) * (p45 + t2 * p67);     \
    float##N e = p * as_float##N((ki + 127) << 23);                   \
    float##N lo = x < 0.0f ? (float##N)(0.0f) : x;                    \
    return x >= -87.0f ? (x > 88.0f ? (float##N)(INFINITY) : e) : lo; \
  }
SF_EXP_VEC(8)
SF_EXP_VEC(16)
#undef SF_EXP_VEC
#endif

/* Jacobi sweeps: cyclic Jacobi converges quadratically; 3x3 float matrices are diagonal to
 * rounding after 4 sweeps (their off-diagonal entries underflow to exact zeros after 4-5), 6
 * leave a margin. Host and device get the same results (see sf_eig_sym3). */
#define SF_JACOBI_SWEEPS 6

/* Point flags (one byte per point). */
#define SF_FLAG_ISOLATED_MCM 1u /* fewer than 4 in the ball in some MCM step: not moved there */
#define SF_FLAG_ISOLATED 2u     /* fewer than 4 in the ball on the smooth cloud: no frame */
#define SF_FLAG_DEGENERATE 4u   /* frame from the fallback tangent (near-zero eigen-gap) */
#define SF_FLAG_BILATERAL 8u    /* fewer than 4 in the ball in some bilateral step */

/* Minimum ball count (self included) to fit a plane. */
#define SF_MIN_BALL 4u

/* A bilateral step keeping the sides apart (DenoiseParams::separate_sides) trusts a point's
 * input normal when it agrees (dot > 0) with at least 1 / SF_SIDE_TRUST of the other points of
 * its ball: a lone flipped normal disagrees with nearly all of them and would leave its point
 * averaging the far side only; such a point averages the whole ball. */
#define SF_SIDE_TRUST 4u

typedef struct {
  float x, y, z;
} sf_vec3;

/* Symmetric 3x3 matrix, upper triangle. */
typedef struct {
  float a00, a01, a02, a11, a12, a22;
} sf_sym3;

/* Eigen-decomposition: val ascending, vec[k] the unit eigenvector of val[k]. */
typedef struct {
  float val[3];
  sf_vec3 vec[3];
} sf_eig3;

SF_INLINE sf_vec3 sf_v3(float x, float y, float z) {
  sf_vec3 r;
  r.x = x;
  r.y = y;
  r.z = z;
  return r;
}
SF_INLINE sf_vec3 sf_add(sf_vec3 a, sf_vec3 b) {
  return sf_v3(a.x + b.x, a.y + b.y, a.z + b.z);
}
SF_INLINE sf_vec3 sf_sub(sf_vec3 a, sf_vec3 b) {
  return sf_v3(a.x - b.x, a.y - b.y, a.z - b.z);
}
SF_INLINE sf_vec3 sf_scale(sf_vec3 a, float s) {
  return sf_v3(a.x * s, a.y * s, a.z * s);
}
SF_INLINE float sf_dot(sf_vec3 a, sf_vec3 b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
SF_INLINE sf_vec3 sf_cross(sf_vec3 a, sf_vec3 b) {
  return sf_v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
SF_INLINE float sf_norm(sf_vec3 a) {
  return SF_SQRT(sf_dot(a, a));
}
/* Unit vector along a; the zero vector stays zero. */
SF_INLINE sf_vec3 sf_normalize(sf_vec3 a) {
  float l = sf_norm(a);
  if (l > 0.0f) return sf_scale(a, 1.0f / l);
  return a;
}

SF_INLINE sf_sym3 sf_sym3_zero(void) {
  sf_sym3 m;
  m.a00 = 0.0f;
  m.a01 = 0.0f;
  m.a02 = 0.0f;
  m.a11 = 0.0f;
  m.a12 = 0.0f;
  m.a22 = 0.0f;
  return m;
}
/* m + d d^T */
SF_INLINE sf_sym3 sf_sym3_add_outer(sf_sym3 m, sf_vec3 d) {
  m.a00 = m.a00 + d.x * d.x;
  m.a01 = m.a01 + d.x * d.y;
  m.a02 = m.a02 + d.x * d.z;
  m.a11 = m.a11 + d.y * d.y;
  m.a12 = m.a12 + d.y * d.z;
  m.a22 = m.a22 + d.z * d.z;
  return m;
}
/* m + w d d^T (weighted accumulation) */
SF_INLINE sf_sym3 sf_sym3_add_outer_w(sf_sym3 m, sf_vec3 d, float w) {
  sf_vec3 wd = sf_scale(d, w);
  m.a00 = m.a00 + wd.x * d.x;
  m.a01 = m.a01 + wd.x * d.y;
  m.a02 = m.a02 + wd.x * d.z;
  m.a11 = m.a11 + wd.y * d.y;
  m.a12 = m.a12 + wd.y * d.z;
  m.a22 = m.a22 + wd.z * d.z;
  return m;
}
SF_INLINE sf_sym3 sf_sym3_scale(sf_sym3 m, float s) {
  m.a00 = m.a00 * s;
  m.a01 = m.a01 * s;
  m.a02 = m.a02 * s;
  m.a11 = m.a11 * s;
  m.a12 = m.a12 * s;
  m.a22 = m.a22 * s;
  return m;
}

/* The Jacobi solver, scalar (host and device) and, in OpenCL, 16 lanes wide (float16): the same
 * operations lane by lane, so both give the scalar results bit for bit. */
#include "common/sf_eig_body.h"
SF_EIG_DEFINE(float, int, _f)
#ifdef __OPENCL_VERSION__
SF_EIG_DEFINE(float16, int16, _f16)
#endif

/* Eigenvalues (ascending) and unit eigenvectors of a symmetric 3x3 matrix (sf_eig_sym3_raw). */
SF_INLINE sf_eig3 sf_eig_sym3(sf_sym3 m) {
  float o[12];
  sf_eig_sym3_raw_f(m.a00, m.a01, m.a02, m.a11, m.a12, m.a22, o);
  sf_eig3 e;
  for (int k = 0; k < 3; ++k) {
    e.val[k] = o[k];
    e.vec[k] = sf_v3(o[3 + 3 * k], o[4 + 3 * k], o[5 + 3 * k]);
  }
  return e;
}

/* Ball-boundary taper of the MCM weights: 1 inside the radius (1 - taper) r, then falling
 * linearly in d^2 to 0 at r, so that a point crossing the ball's boundary enters with weight 0
 * and a float-rounding difference in its distance changes the fit continuously, not by a whole
 * member. inv_shell = 1 / (r^2 - ((1 - taper) r)^2) from sf_taper_inv_shell (host side);
 * d2 <= r2. */
SF_INLINE float sf_taper_weight(float d2, float r2, float inv_shell) {
  float w = (r2 - d2) * inv_shell;
  return w < 1.0f ? w : 1.0f;
}
/* inv_shell of sf_taper_weight for a taper in (0, 1]; 0 (no taper) when taper <= 0 or the shell
 * is empty in float. */
SF_INLINE float sf_taper_inv_shell(float r, float taper) {
  float r2 = r * r;
  float rin = (1.0f - taper) * r;
  float shell = r2 - rin * rin;
  if (!(taper > 0.0f) || !(shell > 0.0f)) return 0.0f;
  return 1.0f / shell;
}

/* Unit tangent from the coordinate axis least aligned with n (first axis on ties), projected on
 * the tangent plane: the deterministic fallback where the normal covariance is degenerate. */
SF_INLINE sf_vec3 sf_fallback_tangent(sf_vec3 n) {
  float ax = SF_FABS(n.x), ay = SF_FABS(n.y), az = SF_FABS(n.z);
  sf_vec3 e = sf_v3(1.0f, 0.0f, 0.0f);
  if (ay < ax && ay <= az)
    e = sf_v3(0.0f, 1.0f, 0.0f);
  else if (az < ax && az < ay)
    e = sf_v3(0.0f, 0.0f, 1.0f);
  return sf_normalize(sf_sub(e, sf_scale(n, sf_dot(e, n))));
}

/* Index of node (i, j) of a G x G descriptor: i along t1 (x), j along t2 (y). */
#define SF_NODE(i, j, g) ((j) * (g) + (i))

/* Orientation rule (ALGORITHM.md section 4): 1 if the frame (-t1, -t2) must be used, 0 to keep
 * (t1, t2). The first quadrant is the nodes with i >= G/2 and j >= G/2 (integer division: for odd
 * G that is x >= 0, y >= 0). Under the 180-degree rotation node (i, j) becomes (G-1-i, G-1-j),
 * so the flipped frame's first quadrant is i <= (G-1)/2, j <= (G-1)/2 of the current grid. Flip
 * if its standard deviation is larger. Variances within a relative SF_FLIP_TIE of each other
 * are a tie that rounding would decide (a linear field, as near an edge, has exactly equal
 * quadrant variances): there the quadrant with the larger mean goes first, and a tie in both
 * keeps the frame. Two-pass population variance, nodes visited j-major, then i, ascending.
 * d points to private memory in OpenCL. */
#define SF_FLIP_TIE 1e-3f
SF_INLINE int sf_orientation_flip(const float* d, int g) {
  int h = g / 2;
  int lo = (g - 1) / 2; /* last index of the flipped quadrant */
  float m_keep = 0.0f, m_flip = 0.0f;
  int cnt = 0;
  for (int j = h; j < g; ++j)
    for (int i = h; i < g; ++i) {
      m_keep = m_keep + d[SF_NODE(i, j, g)];
      ++cnt;
    }
  for (int j = 0; j <= lo; ++j)
    for (int i = 0; i <= lo; ++i) m_flip = m_flip + d[SF_NODE(i, j, g)];
  m_keep = m_keep / (float)cnt;
  m_flip = m_flip / (float)cnt;
  float v_keep = 0.0f, v_flip = 0.0f;
  for (int j = h; j < g; ++j)
    for (int i = h; i < g; ++i) {
      float t = d[SF_NODE(i, j, g)] - m_keep;
      v_keep = v_keep + t * t;
    }
  for (int j = 0; j <= lo; ++j)
    for (int i = 0; i <= lo; ++i) {
      float t = d[SF_NODE(i, j, g)] - m_flip;
      v_flip = v_flip + t * t;
    }
  float tie = SF_FLIP_TIE * (v_flip + v_keep);
  if (v_flip - v_keep > tie) return 1;
  if (v_keep - v_flip > tie) return 0;
  return m_flip > m_keep ? 1 : 0;
}

/* The descriptor seen from the flipped frame: node (i, j) <-> (G-1-i, G-1-j), in place. */
SF_INLINE void sf_rotate180(float* d, int g) {
  int n = g * g;
  for (int k = 0; k < n / 2; ++k) {
    float t = d[k];
    d[k] = d[n - 1 - k];
    d[n - 1 - k] = t;
  }
}

/* Solve A x = b in place for a symmetric positive definite n x n matrix (row-major, full storage)
 * by Cholesky; b receives x. Returns 0 if a pivot is not positive (x then undefined). Used by the
 * ridge RBF interpolation. Pointers are private memory in OpenCL. */
SF_INLINE int sf_cholesky_solve(float* a, float* b, int n) {
  for (int j = 0; j < n; ++j) {
    float d = a[j * n + j];
    for (int k = 0; k < j; ++k) d = d - a[j * n + k] * a[j * n + k];
    if (!(d > 0.0f)) return 0;
    d = SF_SQRT(d);
    a[j * n + j] = d;
    for (int i = j + 1; i < n; ++i) {
      float s = a[i * n + j];
      for (int k = 0; k < j; ++k) s = s - a[i * n + k] * a[j * n + k];
      a[i * n + j] = s / d;
    }
  }
  for (int i = 0; i < n; ++i) { /* L y = b */
    float s = b[i];
    for (int k = 0; k < i; ++k) s = s - a[i * n + k] * b[k];
    b[i] = s / a[i * n + i];
  }
  for (int i = n - 1; i >= 0; --i) { /* L^T x = y */
    float s = b[i];
    for (int k = i + 1; k < n; ++k) s = s - a[k * n + i] * b[k];
    b[i] = s / a[i * n + i];
  }
  return 1;
}

#endif /* SF_GEOM_H */
