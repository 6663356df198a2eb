/* The float half of carm_runtime_dual: this file is compiled with CARM_SINGLE_PRECISION (the
 * PUBLIC definition of carm_runtime_f32, which only the library carm_dual_f32 links), so
 * every carm_* name here is the float library's. */
#include "dual.h"

#include "carm/carm.h"

#ifndef CARM_SINGLE_PRECISION
#error "dual_f32.c must be compiled against carm_runtime_f32"
#endif

int dual_f32_eval(const void *blob, size_t size, double alpha, double beta, double sid,
                  double P[12], dual_facts *facts) {
  static carm_model m; /* static: the model is 10 KiB */
  carm_pose pose;
  size_t bad = 0;
  int i, st = (int)carm_load(&m, blob, size, &bad);
  facts->model_size = sizeof m;
  facts->real_size = sizeof(carm_real);
  facts->version = carm_version();
  if (st != CARM_OK) return st;
  st = (int)carm_eval(&m, (carm_real)alpha, (carm_real)beta, (carm_real)sid, &pose);
  if (st != CARM_OK) return st;
  for (i = 0; i < 12; ++i) P[i] = (double)pose.P[i / 4][i % 4];
  return st;
}
