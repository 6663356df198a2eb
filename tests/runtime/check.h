/* A tiny C99 test harness: CHECK / CHECK_NEAR count passes and failures, print only the
 * failures, and CHECK_FINISH prints the last line "N passed, N failed" and gives the exit
 * code. Only printf, so it runs under semihosting. One test program per binary. */
#ifndef CARM_CHECK_H
#define CARM_CHECK_H

#include <math.h>
#include <stdio.h>

/* Named tolerances (why each is what it is: docs/runtime.md). */
#define TOL_GOLDEN_REL 1e-9     /* runtime (double) vs the Eigen reference, relative */
#define TOL_EXACT 1e-12         /* identities that hold to rounding, values of order 1 */
#define TOL_MM 1e-9             /* mm, values of order 1e3 computed two ways in double */
#define TOL_PX 1e-9             /* px, values of order 1e3 computed two ways in double */
#define TOL_F32_PX 0.01         /* single precision: projected pixels vs the double reference */

static int check_passed_count = 0;
static int check_failed_count = 0;

static int check_report(int ok, const char *file, int line, const char *what) {
  if (ok) {
    ++check_passed_count;
  } else {
    ++check_failed_count;
    printf("FAIL %s:%d: %s\n", file, line, what);
  }
  return ok;
}

#define CHECK(cond) check_report((cond) ? 1 : 0, __FILE__, __LINE__, #cond)

/* |a - b| <= tol, NaN fails */
#define CHECK_NEAR(a, b, tol)                                                             \
  do {                                                                                    \
    const double check_a_ = (double)(a), check_b_ = (double)(b);                          \
    if (!check_report(fabs(check_a_ - check_b_) <= (tol), __FILE__, __LINE__,            \
                      #a " ~ " #b " within " #tol))                                       \
      printf("     %.17g vs %.17g (diff %.3g)\n", check_a_, check_b_, check_a_ - check_b_); \
  } while (0)

#define CHECK_EQ_INT(a, b)                                                                \
  do {                                                                                    \
    const long check_a_ = (long)(a), check_b_ = (long)(b);                                \
    if (!check_report(check_a_ == check_b_, __FILE__, __LINE__, #a " == " #b))           \
      printf("     %ld vs %ld\n", check_a_, check_b_);                                    \
  } while (0)

#define CHECK_FINISH()                                                        \
  do {                                                                        \
    printf("%d passed, %d failed\n", check_passed_count, check_failed_count); \
    return check_failed_count == 0 && check_passed_count > 0 ? 0 : 1;         \
  } while (0)

#endif
