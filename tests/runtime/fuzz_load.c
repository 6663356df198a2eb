/* libFuzzer target for carm_load (built with -DCARM_FUZZ=ON and clang), also linked into
 * fuzz_replay.c, which replays the committed corpus as an ordinary CTest test. Beyond "no
 * crash", it checks the loader's contract and aborts when it is broken: a rejected blob
 * leaves the model unloaded with bad_offset inside the blob; an accepted one evaluates to
 * finite numbers or a documented error (FLEX: also CARM_ERR_BAD_POSE where its terms make
 * fx or fy <= 0). */
#define CARM_NO_ATTRIBUTES 1
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "carm/carm.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void require(int ok) {
  if (!ok) abort();
}

static void check_blob(const uint8_t *data, size_t size) {
  static const double q[6][3] = {{0, 0, 1000}, {30, 20, 1000}, {-60, -30, 1100},
                                 {200, 90, 950}, {-179, -89, 1e4}, {0.5, -0.5, 0.1}};
  carm_model m;
  carm_pose p;
  carm_info info;
  size_t bad = 0;
  int i, k;
  const carm_status s = carm_load(&m, data, size, &bad);
  if (s != CARM_OK) {
    require(s >= CARM_ERR_TRUNCATED && s <= CARM_ERR_LIMIT);
    require(bad <= size);
    require(carm_eval(&m, 0, 0, 1000, &p) == CARM_ERR_NOT_LOADED);
    return;
  }
  require(carm_get_info(&m, &info) == CARM_OK);
  for (i = 0; i < 6; ++i) {
    const carm_status e = carm_eval(&m, (carm_real)q[i][0], (carm_real)q[i][1], (carm_real)q[i][2], &p);
    if (e == CARM_ERR_SID_NOT_CALIBRATED || e == CARM_ERR_NONFINITE_RESULT) continue;
    if (e == CARM_ERR_BAD_POSE && info.kind == CARM_KIND_FLEX) continue;
    require(e == CARM_OK);
    for (k = 0; k < 12; ++k) require(isfinite(p.P[k / 4][k % 4]));
    for (k = 0; k < 3; ++k) require(isfinite(p.source_w[k]) && isfinite(p.detector_centre_w[k]));
  }
}

/* Each input twice: as given (framing, CRC) and with its CRC made right, so that random
 * mutations reach the section validators instead of stopping at the CRC. */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  static uint8_t fixed[1 << 16];
  check_blob(data, size);
  if (size >= 4 && size <= sizeof fixed) {
    uint32_t crc;
    memcpy(fixed, data, size);
    crc = carm_crc32(fixed, size - 4);
    fixed[size - 4] = (uint8_t)crc;
    fixed[size - 3] = (uint8_t)(crc >> 8);
    fixed[size - 2] = (uint8_t)(crc >> 16);
    fixed[size - 1] = (uint8_t)(crc >> 24);
    check_blob(fixed, size);
  }
  return 0;
}
