/* sf_eig_body.h: the symmetric 3x3 Jacobi eigen solver written once, as a macro over a scalar
 * or OpenCL vector type; sf_geom.h instantiates it for float (host and device) and, in OpenCL,
 * for float16 (the same operations lane by lane). */
#ifndef SF_EIG_BODY_H
#define SF_EIG_BODY_H

/* The exact early exit (most matrices reach it after 4 sweeps): once every off-diagonal entry
 * is zero, each further rotation is skipped and changes nothing. On the host per matrix; on the
 * device once all the lanes are diagonal (SF_EIG_ANY##SFX: the mask test of the lane type), the
 * sweeps unrolled. */
#ifdef __OPENCL_VERSION__
#define SF_EIG_UNROLL _Pragma("unroll")
#define SF_EIG_ANY_f(v) (v)
#define SF_EIG_ANY_f16(v) sf_any16(v)
#else
#define SF_EIG_UNROLL
#define SF_EIG_ANY_f(v) (v)
#endif
#define SF_EIG_EXIT_IF_DIAGONAL(SFX, a01, a02, a12) \
  if (!SF_EIG_ANY##SFX(((a01) != 0.0f) | ((a02) != 0.0f) | ((a12) != 0.0f))) break;

/* SF_EIG_DEFINE(REAL, INT, SFX) defines sf_jacobi_pair##SFX, sf_eig_cswap##SFX, sf_eig_sign##SFX
 * and sf_eig_sym3_raw##SFX over REAL (float or float16), INT being a comparison's type (int or
 * int16: 0 / 1 or 0 / -1, both work as conditions of ?:). */
#define SF_EIG_DEFINE(REAL, INT, SFX)                                                              \
  /* One Jacobi rotation annihilating the off-diagonal entry *apq of the pair (p, q), r the third  \
   * index (*arp, *arq the entries (r, p), (r, q) of the symmetric matrix), accumulated into the   \
   * eigenvector columns p and q (*vkp, *vkq: row k). Branch-free: every result is selected, so    \
   * that it runs lane-wise on vector types, and apq == 0 leaves every value as it is, bit for     \
   * bit, as a skipped rotation does. The guarded denominators keep unselected operands finite. */ \
  SF_INLINE void sf_jacobi_pair##SFX(REAL* app, REAL* aqq, REAL* apq, REAL* arp, REAL* arq,        \
                                     REAL* v0p, REAL* v0q, REAL* v1p, REAL* v1q, REAL* v2p,        \
                                     REAL* v2q) {                                                  \
    const REAL pq = *apq;                                                                          \
    const INT skip = pq == 0.0f;                                                                   \
    const REAL theta = (*aqq - *app) / (skip ? (REAL)1.0f : 2.0f * pq);                            \
    const REAL at = SF_FABS(theta);                                                                \
    /* theta^2 would overflow: t = 1/(2 theta) to float precision */                               \
    const INT huge = at > 1.0e18f;                                                                 \
    const REAL th = huge ? (REAL)1.0f : theta;                                                     \
    REAL tn = 1.0f / (at + SF_SQRT(th * th + 1.0f));                                               \
    tn = theta < 0.0f ? -tn : tn;                                                                  \
    const REAL t = huge ? 0.5f / (huge ? theta : (REAL)1.0f) : tn;                                 \
    const REAL c = 1.0f / SF_SQRT(t * t + 1.0f);                                                   \
    const REAL s = t * c;                                                                          \
    const REAL rp = *arp, rq = *arq;                                                               \
    const REAL x0p = *v0p, x0q = *v0q, x1p = *v1p, x1q = *v1q, x2p = *v2p, x2q = *v2q;             \
    *app = skip ? *app : *app - t * pq;                                                            \
    *aqq = skip ? *aqq : *aqq + t * pq;                                                            \
    *apq = skip ? pq : (REAL)0.0f;                                                                 \
    *arp = skip ? rp : c * rp - s * rq;                                                            \
    *arq = skip ? rq : s * rp + c * rq;                                                            \
    *v0p = skip ? x0p : c * x0p - s * x0q;                                                         \
    *v0q = skip ? x0q : s * x0p + c * x0q;                                                         \
    *v1p = skip ? x1p : c * x1p - s * x1q;                                                         \
    *v1q = skip ? x1q : s * x1p + c * x1q;                                                         \
    *v2p = skip ? x2p : c * x2p - s * x2q;                                                         \
    *v2q = skip ? x2q : s * x2p + c * x2q;                                                         \
  }                                                                                                \
                                                                                                   \
  /* Compare-exchange of two (eigenvalue, eigenvector) slots: swapped where *dj < *di. */          \
  SF_INLINE void sf_eig_cswap##SFX(REAL* di, REAL* ui, REAL* dj, REAL* uj) {                       \
    const INT sw = *dj < *di;                                                                      \
    const REAL a = *di, b = *dj;                                                                   \
    *di = sw ? b : a;                                                                              \
    *dj = sw ? a : b;                                                                              \
    for (int k = 0; k < 3; ++k) {                                                                  \
      const REAL u = ui[k], w = uj[k];                                                             \
      ui[k] = sw ? w : u;                                                                          \
      uj[k] = sw ? u : w;                                                                          \
    }                                                                                              \
  }                                                                                                \
                                                                                                   \
  /* u with its component of largest magnitude (first one on ties) made positive, in place. */     \
  SF_INLINE void sf_eig_sign##SFX(REAL* u) {                                                       \
    const REAL ax = SF_FABS(u[0]), ay = SF_FABS(u[1]), az = SF_FABS(u[2]);                         \
    const INT py = (ay > ax) & (ay >= az);                                                         \
    const INT pz = (!py) & (az > ax) & (az > ay);                                                  \
    const REAL big = py ? u[1] : (pz ? u[2] : u[0]);                                               \
    const INT neg = big < 0.0f;                                                                    \
    for (int k = 0; k < 3; ++k) u[k] = neg ? u[k] * -1.0f : u[k];                                  \
  }                                                                                                \
                                                                                                   \
  /* Eigen-decomposition of the symmetric matrix (m00, m01, m02, m11, m12, m22): out[0..2] the     \
   * eigenvalues ascending, out[3 + 3 k .. 5 + 3 k] the unit eigenvector of out[k]. Cyclic Jacobi  \
   * with a fixed sweep count on the matrix scaled by its largest entry (scale invariance, no      \
   * under/overflow); ties in eigenvalue keep the Jacobi order (stable sort); each eigenvector's   \
   * component of largest magnitude (first one on ties) is positive. Scalars and selects only. */  \
  SF_INLINE void sf_eig_sym3_raw##SFX(REAL m00, REAL m01, REAL m02, REAL m11, REAL m12, REAL m22,  \
                                      REAL* out) {                                                 \
    REAL s = SF_FABS(m00);                                                                         \
    s = SF_FABS(m01) > s ? SF_FABS(m01) : s;                                                       \
    s = SF_FABS(m02) > s ? SF_FABS(m02) : s;                                                       \
    s = SF_FABS(m11) > s ? SF_FABS(m11) : s;                                                       \
    s = SF_FABS(m12) > s ? SF_FABS(m12) : s;                                                       \
    s = SF_FABS(m22) > s ? SF_FABS(m22) : s;                                                       \
    const INT pos = s > 0.0f;                                                                      \
    const REAL inv = pos ? 1.0f / (pos ? s : (REAL)1.0f) : (REAL)0.0f;                             \
    REAL a00 = m00 * inv, a01 = m01 * inv, a02 = m02 * inv;                                        \
    REAL a11 = m11 * inv, a12 = m12 * inv, a22 = m22 * inv;                                        \
    REAL v00 = 1.0f, v01 = 0.0f, v02 = 0.0f;                                                       \
    REAL v10 = 0.0f, v11 = 1.0f, v12 = 0.0f;                                                       \
    REAL v20 = 0.0f, v21 = 0.0f, v22 = 1.0f;                                                       \
    SF_EIG_UNROLL                                                                                  \
    for (int sweep = 0; sweep < SF_JACOBI_SWEEPS; ++sweep) {                                       \
      SF_EIG_EXIT_IF_DIAGONAL(SFX, a01, a02, a12)                                                  \
      sf_jacobi_pair##SFX(&a00, &a11, &a01, &a02, &a12, &v00, &v01, &v10, &v11, &v20, &v21);       \
      sf_jacobi_pair##SFX(&a00, &a22, &a02, &a01, &a12, &v00, &v02, &v10, &v12, &v20, &v22);       \
      sf_jacobi_pair##SFX(&a11, &a22, &a12, &a01, &a02, &v01, &v02, &v11, &v12, &v21, &v22);       \
    }                                                                                              \
    /* stable 3-element sort by eigenvalue, ascending: a 3-comparator network (the last exchange   \
     * is a no-op unless the second one swapped, as in insertion sort) */                          \
    out[0] = a00;                                                                                  \
    out[1] = a11;                                                                                  \
    out[2] = a22;                                                                                  \
    out[3] = v00;                                                                                  \
    out[4] = v10;                                                                                  \
    out[5] = v20;                                                                                  \
    out[6] = v01;                                                                                  \
    out[7] = v11;                                                                                  \
    out[8] = v21;                                                                                  \
    out[9] = v02;                                                                                  \
    out[10] = v12;                                                                                 \
    out[11] = v22;                                                                                 \
    sf_eig_cswap##SFX(&out[0], &out[3], &out[1], &out[6]);                                         \
    sf_eig_cswap##SFX(&out[1], &out[6], &out[2], &out[9]);                                         \
    sf_eig_cswap##SFX(&out[0], &out[3], &out[1], &out[6]);                                         \
    for (int k = 0; k < 3; ++k) {                                                                  \
      out[k] = out[k] * s;                                                                         \
      sf_eig_sign##SFX(&out[3 + 3 * k]);                                                           \
    }                                                                                              \
  }

#endif /* SF_EIG_BODY_H */
