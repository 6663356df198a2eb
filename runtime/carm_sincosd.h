/* carm__sincosd: sine and cosine of an angle in degrees, without libm's sin and cos, in the
 * working precision (carm_real). Internal; static inline so that carm_eval and the batch
 * loop (carm_batch.c) each inline it, and straight-line (selects, no branch on the data
 * except the rare huge-angle reduction) so that GCC vectorises the batch loop at -O3
 * without -ffast-math.
 *
 * Method:
 *   1. Range reduction in degrees, exact: q = nearest integer to x / 90, r = x - 90 q.
 *      90 q is exact (q < 2^46 in double, 2^19 in float) and so is the subtraction
 *      (Sterbenz: 90 q is within a factor 2 of x when q != 0), so |r| <= 45 (plus the
 *      rounding of x / 90, a hair) and r has no error. Multiples of 90 give r = 0 exactly,
 *      hence sine and cosine exactly 0 and +-1 there.
 *      Above CARM__SINCOSD_FAST_MAX every representable angle is an integer and fmod(x, 360)
 *      is exact, so the angle is first brought to (-360, 360) by it (the only libm call;
 *      C-arm angles never get there).
 *   2. t = r pi / 180 (one rounding) and the kernels on |t| <= pi/4 (+ a hair):
 *      double: fdlibm's minimax __kernel_sin (degree 13) and __kernel_cos (degree 14, the
 *      cosine with 1 - t^2/2 split so that its rounding error is added back), each within
 *      2^-58 of the function in exact arithmetic;
 *      float: Taylor polynomials through t^9 (sine) and t^10 (cosine), truncation below
 *      2e-9 relative on |t| <= 0.81.
 *   3. The quadrant n = q mod 4 (from q in floating point, so that vector lanes stay
 *      double or float wide) rotates the two results by n quarter turns, with factors
 *      that are exactly 0 or +-1: arithmetic instead of selects.
 * Accuracy: tests/runtime/sincosd_test.c measures it against libm (sin(x * pi / 180)) over
 * a dense sweep; figures in docs/runtime.md. NaN in gives NaN out; +-Inf gives NaN (fmod).
 * carm_eval checks its inputs before, so neither reaches it from there. */
#ifndef CARM_SINCOSD_H
#define CARM_SINCOSD_H

#include "carm_internal.h"

#ifdef CARM_SINGLE_PRECISION
#define CARM__ROUND_MAGIC 12582912.0f         /* 1.5 * 2^23: (y + M) - M rounds |y| < 2^22 */
#define CARM__SINCOSD_FAST_MAX 16777216.0f    /* 2^24: above, every float is an even integer */
#define CARM__FMOD fmodf
#else
#define CARM__ROUND_MAGIC 6755399441055744.0  /* 1.5 * 2^52: (y + M) - M rounds |y| < 2^51 */
#define CARM__SINCOSD_FAST_MAX 4503599627370496.0 /* 2^52: above, every double is an integer */
#define CARM__FMOD fmod
#endif

/* y rounded to the nearest integer (ties to even), |y| < 2^22 (float) or 2^51 (double). Not
 * valid under -ffast-math (reassociation), which the runtime is never built with. The sum
 * is assigned before the subtraction: where float arithmetic runs in double
 * (FLT_EVAL_METHOD 1, e.g. s390x gcc), only an assignment rounds it to float (C99 5.1.2.3,
 * gcc's -fexcess-precision=standard in ISO C mode). */
static inline carm_real carm__round_small(carm_real y) {
  const carm_real shifted = y + CARM__ROUND_MAGIC;
  return shifted - CARM__ROUND_MAGIC;
}

/* sin(t) and cos(t) for |t| <= pi/4 (a little beyond is fine). */
static inline void carm__sincos_kernel(carm_real t, carm_real *s, carm_real *c) {
  const carm_real z = t * t;
#ifdef CARM_SINGLE_PRECISION
  *s = t + t * z * (-1.66666672e-01f + z * (8.33333377e-03f + z * (-1.98412701e-04f +
                                                                  z * 2.75573188e-06f)));
  *c = 1.0f - 0.5f * z +
       z * z * (4.16666679e-02f + z * (-1.38888892e-03f + z * (2.48015876e-05f +
                                                              z * -2.75573188e-07f)));
#else
  /* fdlibm k_sin.c / k_cos.c (FreeBSD msun), coefficients and evaluation order */
  const carm_real w = z * z;
  const carm_real rs = 8.33333333332248946124e-03 +
                       z * (-1.98412698298579493134e-04 + z * 2.75573137070700676789e-06) +
                       z * w * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10);
  const carm_real rc = z * (4.16666666666666019037e-02 +
                            z * (-1.38888888888741095749e-03 + z * 2.48015872894767294178e-05)) +
                       w * w * (-2.75573143513906633035e-07 +
                                z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11));
  const carm_real hz = 0.5 * z, one_hz = 1.0 - hz;
  *s = t + z * t * (-1.66666666666666324348e-01 + z * rs);
  *c = one_hz + (((1.0 - one_hz) - hz) + z * rc); /* (1 - one_hz) - hz: one_hz's rounding */
#endif
}

/* *s = sin(x degrees), *c = cos(x degrees) for |x| < CARM__SINCOSD_FAST_MAX (else NaN or
 * garbage): no branch at all, the body of carm_eval_batch's vectorised loop. */
static inline void carm__sincosd_fast(carm_real x, carm_real *s, carm_real *c) {
  carm_real q, r, n, a, cn, sn, sk, ck;
  q = carm__round_small(x * (carm_real)(1.0 / 90.0));
  r = x - (carm_real)90 * q;                         /* exact, |r| <= 45 (+ a hair) */
  carm__sincos_kernel(r * (carm_real)CARM__DEG_TO_RAD, &sk, &ck);
  /* rotate (sk, ck) by n quarter turns, n = q mod 4 in {-2 .. 2}: cos(90 n) = 1 - |n| and
   * sin(90 n) = n (2 - |n|) are 0 or +-1 exactly, so each result is one kernel value (plus
   * an exact zero), negated or not: no compare, no select */
  n = q - (carm_real)4 * carm__round_small(q * (carm_real)0.25);
  a = CARM__FABS(n);
  cn = (carm_real)1 - a;
  sn = n * ((carm_real)2 - a);
  *s = sk * cn + ck * sn;
  *c = ck * cn - sk * sn;
}

/* *s = sin(x degrees), *c = cos(x degrees), any x. */
static inline void carm__sincosd(carm_real x, carm_real *s, carm_real *c) {
  if (!(CARM__FABS(x) < CARM__SINCOSD_FAST_MAX)) x = CARM__FMOD(x, (carm_real)360); /* rare */
  carm__sincosd_fast(x, s, c);
}

#endif
