/* carm__sincosd (runtime/carm_sincosd.h) against libm and against exact values:
 *   - a dense sweep over [-1080, 1080] degrees and pseudo-random angles up to 1e6 degrees,
 *     against sin / cos of the angle reduced to [-180, 180] and converted to radians in a
 *     wider type (long double where it is wider than carm_real, else double);
 *   - exact 0 and +-1 at every multiple of 90 degrees, up to 90 * 2^45;
 *   - huge angles (up to the largest finite value) against their residue mod 360 computed
 *     with integers (every such value is an integer);
 *   - the symmetries sin(-x) = -sin(x), cos(-x) = cos(x) bit for bit; NaN and Inf give NaN.
 * Prints the largest errors in units of the last place (the figures of docs/runtime.md). */
#include "carm_sincosd.h"

#include <float.h>
#include <stdint.h>
#include <string.h>

#include "check.h"

#ifdef CARM_SINGLE_PRECISION
#define REAL_EPS FLT_EPSILON
typedef double wide_real; /* reference type: wider than float everywhere */
#define WIDE_SIN sin
#define WIDE_COS cos
#define WIDE_FMOD fmod
#define WIDE_PI 3.14159265358979323846
/* Named tolerances, ulps of the result (ulp = eps * max(|ref|, 2^-k) near 0, see ulp_err):
 * float kernel rounding measured below 1.5 ulp; the bound leaves a margin. */
#define TOL_SINCOSD_ULP 2.0
#else
#define REAL_EPS DBL_EPSILON
#if LDBL_MANT_DIG > DBL_MANT_DIG
typedef long double wide_real;
#define WIDE_SIN sinl
#define WIDE_COS cosl
#define WIDE_FMOD fmodl
#define WIDE_PI 3.14159265358979323846264338327950288L
#define TOL_SINCOSD_ULP 1.5 /* fdlibm kernels: below 1 ulp, measured */
#else
/* No wider type (Cortex-M: long double is double): the reference's own argument r pi / 180,
 * |r| <= 180, is rounded by up to 2^-52 * 4 in absolute terms, so its values may be off by
 * that much; TOL_REF_ABS allows it on top of the ulp bound. */
typedef double wide_real;
#define WIDE_SIN sin
#define WIDE_COS cos
#define WIDE_FMOD fmod
#define WIDE_PI 3.14159265358979323846
#define TOL_SINCOSD_ULP 1.5
#define TOL_REF_ABS 9e-16
#endif
#endif
#ifndef TOL_REF_ABS
#define TOL_REF_ABS 0.0 /* the wide reference is exact enough */
#endif

/* |got - ref| in ulps of ref; below 2^-10 in magnitude the ulp of 2^-10 counts, so that
 * values near a zero of the function are judged in absolute terms (their tiny ulp would
 * measure the reference's own argument rounding). */
static double ulp_err(carm_real got, wide_real ref) {
  wide_real mag = ref < 0 ? -ref : ref;
  if (mag < (wide_real)(1.0 / 1024)) mag = (wide_real)(1.0 / 1024);
  {
    const wide_real d = (wide_real)got - ref;
    return (double)((d < 0 ? -d : d) / (mag * (wide_real)REAL_EPS));
  }
}

/* sin and cos of x degrees in the wide type: reduced to [-180, 180] first (fmod is exact). */
static void ref_sincosd(carm_real x, wide_real *s, wide_real *c) {
  wide_real r = WIDE_FMOD((wide_real)x, (wide_real)360);
  if (r > 180) r -= 360;
  if (r < -180) r += 360;
  r *= WIDE_PI / 180;
  *s = WIDE_SIN(r);
  *c = WIDE_COS(r);
}

static double worst_s = 0, worst_c = 0;
static long n_compared = 0;
static double worst_libm = 0; /* libm's sin / cos of x pi / 180, for comparison only */

static void check_against_ref(carm_real x) {
  carm_real s, c;
  wide_real rs, rc;
  double es, ec;
  carm__sincosd(x, &s, &c);
  ref_sincosd(x, &rs, &rc);
  ++n_compared;
  es = ulp_err(s, rs);
  ec = ulp_err(c, rc);
  if (fabs((double)((wide_real)s - rs)) <= TOL_REF_ABS) es = 0; /* within the reference's error */
  if (fabs((double)((wide_real)c - rc)) <= TOL_REF_ABS) ec = 0;
  if (es > worst_s) worst_s = es;
  if (ec > worst_c) worst_c = ec;
  if (CARM__FABS(x) <= 1080) { /* beyond, the rounding of x pi / 180 dominates */
    const carm_real t = x * (carm_real)CARM__DEG_TO_RAD;
    const double el = ulp_err(CARM__SIN(t), rs), ecl = ulp_err(CARM__COS(t), rc);
    if (el > worst_libm) worst_libm = el;
    if (ecl > worst_libm) worst_libm = ecl;
  }
  if (!(es <= TOL_SINCOSD_ULP) || !(ec <= TOL_SINCOSD_ULP)) {
    CHECK(es <= TOL_SINCOSD_ULP && ec <= TOL_SINCOSD_ULP);
    printf("     x = %.17g: sin %.17g (%.2f ulp), cos %.17g (%.2f ulp)\n", (double)x,
           (double)s, es, (double)c, ec);
  }
}

static void test_dense_sweep(void) {
  long i;
  uint32_t state = 12345u;
  /* every 1/128 degree over three turns each way: 276481 angles, exact in binary */
  for (i = -138240; i <= 138240; ++i) check_against_ref((carm_real)i / 128);
  /* every hundredth of a degree near the quadrant borders 45 + 90 k, where r = +-45 */
  for (i = -20000; i <= 20000; ++i) check_against_ref((carm_real)45 + (carm_real)i / 1000);
  /* pseudo-random angles in [-1e6, 1e6] (LCG, fixed seed) */
  for (i = 0; i < 200000; ++i) {
    state = state * 1664525u + 1013904223u;
    check_against_ref((carm_real)(((double)state / 4294967296.0 - 0.5) * 2e6));
  }
  /* tiny angles: the sine's relative error counts here (ulp_err's floor is 2^-10) */
  for (i = 1; i < 200; ++i) {
    const carm_real x = (carm_real)ldexp(1.37, (int)(-i / 2)); /* 1.37 .. 1.37 2^-99 deg */
    carm_real s, c;
    wide_real rs, rc;
    carm__sincosd(x, &s, &c);
    ref_sincosd(x, &rs, &rc);
    CHECK_NEAR(((wide_real)s - rs) / rs / (wide_real)REAL_EPS, 0.0, TOL_SINCOSD_ULP);
  }
  printf("largest error against the wide reference: sin %.3f ulp, cos %.3f ulp (bound %.1f)\n",
         worst_s, worst_c, (double)TOL_SINCOSD_ULP);
  printf("(libm's sin / cos of x * pi / 180, |x| <= 1080: up to %.3f ulp)\n",
         worst_libm);
  CHECK(n_compared > 500000); /* the sweep compared what it says */
}

/* Multiples of 90: exact values, never a rounding error. */
static void test_multiples_of_90(void) {
  long k;
  int bad = 0;
  for (k = -4000; k <= 4000; ++k) {
    static const int sin_q[4] = {0, 1, 0, -1}, cos_q[4] = {1, 0, -1, 0};
    const int q = (int)(((k % 4) + 4) % 4);
    carm_real s, c;
    carm__sincosd((carm_real)90 * (carm_real)k, &s, &c);
    bad += s != (carm_real)sin_q[q] || c != (carm_real)cos_q[q];
  }
  CHECK_EQ_INT(bad, 0);
  {
    /* large multiples, still in the fast path: 90 * (4 j + q) */
    static const double big[] = {1024.0, 1048576.0, 4194304.0, 35184372088832.0 /* 2^45 */};
    size_t i;
    int q;
    for (i = 0; i < sizeof big / sizeof big[0]; ++i) {
      if (big[i] * 90 >= (double)CARM__SINCOSD_FAST_MAX) continue; /* float: fmod path below */
      for (q = 0; q < 4; ++q) {
        carm_real s, c;
        carm__sincosd((carm_real)(90.0 * (4 * big[i] + q)), &s, &c);
        CHECK(s == (carm_real)(q == 1 ? 1 : q == 3 ? -1 : 0));
        CHECK(c == (carm_real)(q == 0 ? 1 : q == 2 ? -1 : 0));
      }
    }
  }
  {
    carm_real s, c;
    carm__sincosd(0, &s, &c);
    CHECK(s == 0 && c == 1);
    carm__sincosd(-90, &s, &c);
    CHECK(s == -1 && c == 0);
    carm__sincosd(-180, &s, &c);
    CHECK(s == 0 && c == -1);
    carm__sincosd(30, &s, &c); /* sin 30 = 1/2: within an ulp */
    CHECK_NEAR(s, 0.5, REAL_EPS);
  }
}

/* x mod 360 for a finite x with |x| >= 2^24 (an integer), from its bits: x = m 2^e with
 * integer m, so x mod 360 = (m mod 360) (2^e mod 360) mod 360. Independent of fmod. */
static double residue_360(double x) {
  int e;
  const double frac = frexp(x < 0 ? -x : x, &e); /* |x| = frac 2^e, frac in [0.5, 1) */
  const uint64_t m = (uint64_t)ldexp(frac, 53); /* |x| = m 2^(e - 53) */
  uint64_t res, p = 1;
  int i;
  e -= 53;
  if (e < 0) {
    res = (m >> -e) % 360; /* |x| < 2^53: the shift drops only zero bits (x is an integer) */
  } else {
    for (i = 0; i < e; ++i) p = (p * 2) % 360;
    res = ((m % 360) * p) % 360;
  }
  return x < 0 ? -(double)res : (double)res;
}

static void test_huge_angles(void) {
#ifdef CARM_SINGLE_PRECISION
  static const double xs[] = {16777216.0, 16777218.0, -33554436.0, 1e10, -1e20,
                              3.4028234663852886e38 /* FLT_MAX */, -3.4028234663852886e38,
                              1.5e30};
#else
  static const double xs[] = {4503599627370496.0 /* 2^52 */, 9007199254740994.0, -1e17,
                              1e20, -1e100, 1e300, 1.7976931348623157e308 /* DBL_MAX */,
                              -1.7976931348623157e308, 123456789012345678901234567890.0};
#endif
  size_t i;
  for (i = 0; i < sizeof xs / sizeof xs[0]; ++i) {
    const carm_real x = (carm_real)xs[i];
    const double res = residue_360((double)x);
    carm_real s, c, s_res, c_res;
    carm__sincosd(x, &s, &c);
    carm__sincosd((carm_real)res, &s_res, &c_res); /* the residue: small, checked above */
    CHECK(s == s_res && c == c_res);
    check_against_ref(x);
  }
  {
    /* just below the fast path's limit, still exact multiples of 90 or not */
    const carm_real below = (carm_real)(CARM__SINCOSD_FAST_MAX - 2);
    check_against_ref(below);
    check_against_ref(-below);
  }
}

static void test_symmetry_and_nonfinite(void) {
  long i;
  int bad = 0;
  carm_real s, c;
  for (i = 0; i <= 100000; ++i) {
    const carm_real x = (carm_real)i * (carm_real)0.0137;
    carm_real sp, cp, sm, cm;
    carm__sincosd(x, &sp, &cp);
    carm__sincosd(-x, &sm, &cm);
    bad += sm != -sp || cm != cp;
  }
  CHECK_EQ_INT(bad, 0);
  carm__sincosd((carm_real)NAN, &s, &c);
  CHECK(isnan(s) && isnan(c));
  carm__sincosd((carm_real)INFINITY, &s, &c);
  CHECK(isnan(s) && isnan(c));
  carm__sincosd(-(carm_real)INFINITY, &s, &c);
  CHECK(isnan(s) && isnan(c));
}

int main(void) {
  test_dense_sweep();
  test_multiples_of_90();
  test_huge_angles();
  test_symmetry_and_nonfinite();
  CHECK_FINISH();
}
