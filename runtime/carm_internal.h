/* Internal declarations of the carm runtime; not installed. */
#ifndef CARM_INTERNAL_H
#define CARM_INTERNAL_H

/* The library keeps its own NULL checks: compile it without the nonnull attribute. */
#define CARM__BUILDING_RUNTIME 1
#include "carm/carm.h"

#include <math.h>

/* carm_model.loaded_magic / loaded_check of a successfully loaded model. A zeroed or
 * uninitialised struct matches both only by accident (1 in 2^64). */
#define CARM__LOADED_MAGIC 0x4D524143u /* "CARM" */
#define CARM__LOADED_CHECK(kind) (0xA5C3E10Fu ^ (uint32_t)(kind))

#ifdef CARM_SINGLE_PRECISION
#define CARM__SIN sinf
#define CARM__COS cosf
#define CARM__SQRT sqrtf
#define CARM__FABS fabsf
#else
#define CARM__SIN sin
#define CARM__COS cos
#define CARM__SQRT sqrt
#define CARM__FABS fabs
#endif

#define CARM__DEG_TO_RAD 0.017453292519943295 /* pi / 180 */

/* 1 when m carries the loaded marker. Inline: carm_eval calls it on every evaluation. */
static inline int carm__is_loaded(const carm_model *m) {
  return m->loaded_magic == CARM__LOADED_MAGIC &&
         m->loaded_check == CARM__LOADED_CHECK(m->kind);
}

#endif
