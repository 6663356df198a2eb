/* One program, both libraries: carm_runtime (double, this file) and carm_runtime_f32 (float,
 * dual_f32.c) load the same blobs and evaluate them. The float library's names end in _f32
 * (carm.h), so each half calls its own code; with shared names the linker would bind both
 * halves to one library and one of them would run with a model of the wrong layout. */
#include "carm/carm.h"

#include <math.h>
#include <string.h>

#include "blob_builder.h"
#include "check.h"
#include "dual.h"

#ifdef CARM_SINGLE_PRECISION
#error "dual_test.c is the double half"
#endif

static uint8_t buf[TB_CAPACITY];
static tb_model spec;

int main(void) {
  static carm_model m;
  static const double queries[][3] = {{0, 0, 1000}, {30, -20, 1100}, {-80, 40, 950}};
  static const uint32_t kinds[] = {CARM_KIND_M1, CARM_KIND_M2, CARM_KIND_M3, CARM_KIND_PER_VIEW};
  unsigned k, q;
  int i;
  for (k = 0; k < sizeof kinds / sizeof kinds[0]; ++k) {
    size_t n, bad;
    tb_default(&spec, kinds[k]);
    n = tb_write(&spec, buf, sizeof buf, NULL);
    CHECK(n > 0 && carm_load(&m, buf, n, &bad) == CARM_OK);
    for (q = 0; q < sizeof queries / sizeof queries[0]; ++q) {
      carm_pose pose;
      double P32[12];
      dual_facts facts;
      const carm_status st = carm_eval(&m, queries[q][0], queries[q][1], queries[q][2], &pose);
      const int st32 = dual_f32_eval(buf, n, queries[q][0], queries[q][1], queries[q][2], P32,
                                     &facts);
      CHECK_EQ_INT(st32, st);
      CHECK(facts.real_size == 4 && facts.model_size < sizeof(carm_model));
      CHECK(facts.version == carm_version());
      if (st != CARM_OK || st32 != CARM_OK) continue;
      for (i = 0; i < 12; ++i) { /* float vs double: relative to the row's scale */
        const double scale = fabs(pose.P[i / 4][3]) + fabs(pose.P[i / 4][0]) + 1.0;
        CHECK_NEAR(P32[i], pose.P[i / 4][i % 4], 1e-5 * scale);
      }
    }
    /* a corrupted copy: both refuse it, with the same status */
    buf[n / 2] ^= 0x10;
    {
      double P32[12];
      dual_facts facts;
      size_t bad;
      CHECK_EQ_INT(dual_f32_eval(buf, n, 0, 0, 1000, P32, &facts), CARM_ERR_CRC);
      CHECK_EQ_INT(carm_load(&m, buf, n, &bad), CARM_ERR_CRC);
    }
  }
  CHECK_FINISH();
}
