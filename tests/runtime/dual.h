/* carm_runtime_dual: one program that links carm_runtime and carm_runtime_f32 and uses both.
 * The float calls live in their own translation unit (dual_f32.c); this interface uses no
 * carm type, so that both halves agree on it whatever their precision. */
#ifndef CARM_DUAL_H
#define CARM_DUAL_H

#include <stddef.h>

typedef struct dual_facts {
  size_t model_size, real_size; /* sizeof(carm_model), sizeof(carm_real) of the float half */
  unsigned long version;        /* carm_version() of the float library */
} dual_facts;

/* carm_load + carm_eval in float; P row-major. Returns the carm_status as an int. */
int dual_f32_eval(const void *blob, size_t size, double alpha, double beta, double sid,
                  double P[12], dual_facts *facts);

#endif
