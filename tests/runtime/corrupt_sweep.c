#define CARM_NO_ATTRIBUTES 1
#include "corrupt_sweep.h"

#include <math.h>
#include <string.h>

#include "carm/carm.h"

/* Every bit on hosts. Bare-metal builds under an emulator (soft-float doubles, ~50x slower)
 * set a stride: 7 is prime, so the flipped bits still cover every bit position of a byte. */
#ifndef CARM_SWEEP_BIT_STRIDE
#define CARM_SWEEP_BIT_STRIDE 1
#endif

static void recrc(uint8_t *b, size_t n) {
  const uint32_t c = carm_crc32(b, n - 4);
  b[n - 4] = (uint8_t)c;
  b[n - 3] = (uint8_t)(c >> 8);
  b[n - 2] = (uint8_t)(c >> 16);
  b[n - 1] = (uint8_t)(c >> 24);
}

/* An accepted blob must evaluate to finite numbers (or refuse the SID) everywhere. A FLEX
 * model may also refuse a read-out where its terms make fx or fy <= 0 (CARM_ERR_BAD_POSE). */
static int eval_finite(const carm_model *m) {
  static const double q[5][3] = {
      {0, 0, 1000}, {30, 20, 1000}, {-60, -30, 1100}, {200, 90, 950}, {-179, -89, 1e4}};
  carm_info info;
  int i, k, flex;
  if (carm_get_info(m, &info) != CARM_OK) return 0;
  flex = info.kind == CARM_KIND_FLEX;
  for (i = 0; i < 5; ++i) {
    carm_pose p;
    const carm_status s =
        carm_eval(m, (carm_real)q[i][0], (carm_real)q[i][1], (carm_real)q[i][2], &p);
    if (s == CARM_OK) {
      for (k = 0; k < 9; ++k)
        if (!isfinite(p.K[k / 3][k % 3]) || !isfinite(p.R[k / 3][k % 3])) return 0;
      for (k = 0; k < 12; ++k)
        if (!isfinite(p.P[k / 4][k % 4])) return 0;
      for (k = 0; k < 3; ++k)
        if (!isfinite(p.t[k]) || !isfinite(p.detector_centre_w[k]) || !isfinite(p.source_w[k]))
          return 0;
    } else if (s != CARM_ERR_SID_NOT_CALIBRATED && s != CARM_ERR_NONFINITE_RESULT &&
               !(flex && s == CARM_ERR_BAD_POSE)) {
      return 0;
    }
  }
  return 1;
}

sweep_result corrupt_sweep(const uint8_t *blob, size_t n, uint8_t *work) {
  sweep_result r;
  carm_model m;
  size_t len, bit, bad;
  memset(&r, 0, sizeof r);
  memcpy(work, blob, n);
  if (carm_load(&m, work, n, &bad) != CARM_OK) r.base_rejected = 1;
  for (len = 0; len < n; ++len)
    if (carm_load(&m, work, len, &bad) == CARM_OK) ++r.truncated_accepted;
  for (bit = 0; bit < 8 * n; bit += CARM_SWEEP_BIT_STRIDE) {
    work[bit / 8] ^= (uint8_t)(1u << (bit % 8));
    if (carm_load(&m, work, n, &bad) == CARM_OK) ++r.flips_accepted;
    work[bit / 8] ^= (uint8_t)(1u << (bit % 8));
  }
  for (bit = 0; n >= 4 && bit < 8 * (n - 4); bit += CARM_SWEEP_BIT_STRIDE) {
    work[bit / 8] ^= (uint8_t)(1u << (bit % 8));
    recrc(work, n);
    if (carm_load(&m, work, n, &bad) == CARM_OK) {
      ++r.recrc_accepted;
      if (!eval_finite(&m)) ++r.recrc_bad;
    } else if (bad >= n) {
      ++r.recrc_bad;
    }
    work[bit / 8] ^= (uint8_t)(1u << (bit % 8));
  }
  memcpy(work, blob, n);
  return r;
}
