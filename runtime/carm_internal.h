/* Internal declarations of the carm runtime; not installed. */
#ifndef CARM_INTERNAL_H
#define CARM_INTERNAL_H

/* The library keeps its own NULL checks: compile it without the nonnull attribute. */
#define CARM__BUILDING_RUNTIME 1
#include "carm/carm.h"

#include <math.h>

/* carm_model.loaded_magic / loaded_check of a successfully loaded model. A zeroed or
 * uninitialised struct matches both only by accident (1 in 2^64). */
/* MODL flags (docs/blob-format.md 3.1): bit 1 read-out mirrored in u, bit 2 in v (1.2) */
#define CARM__FLAG_MIRRORED_U 2u
#define CARM__FLAG_MIRRORED_V 4u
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

/* carm_eval after its argument checks, with sa, ca, sb, cb = sin, cos of alpha_deg and
 * beta_deg (carm__sincosd; unused for PER_VIEW). m and out not NULL, m loaded, the three
 * inputs finite. carm_eval and carm_eval_batch (which computes the sines and cosines of
 * many read-outs in one vectorised loop) share it, so their results are the same bits. */
#ifdef CARM_SINGLE_PRECISION
#define carm__eval_sincos carm__eval_sincos_f32
#endif
carm_status carm__eval_sincos(const carm_model *m, carm_real alpha_deg, carm_real beta_deg,
                              carm_real sid_mm, carm_real sa, carm_real ca, carm_real sb,
                              carm_real cb, carm_pose *out);

/* 1 when m carries the loaded marker. Inline: carm_eval calls it on every evaluation. */
static inline int carm__is_loaded(const carm_model *m) {
  return m->loaded_magic == CARM__LOADED_MAGIC &&
         m->loaded_check == CARM__LOADED_CHECK(m->kind);
}

/* fx, fy finite and non-zero (negative for a mirrored read-out: K = F K_proper), the skew,
 * u0, v0 finite: the part of K that carm_project uses. */
static inline int carm__pose_intrinsics_ok(const carm_pose *pose) {
  const carm_real fx = pose->K[0][0], fy = pose->K[1][1];
  return isfinite(fx) && isfinite(fy) && fx != 0 && fy != 0 && isfinite(pose->K[0][1]) &&
         isfinite(pose->K[0][2]) && isfinite(pose->K[1][2]);
}

/* R and t (and the source, when with_source) finite. carm_project asks only after a
 * non-finite X_cam; carm_backproject and the renderer helpers always. */
static inline int carm__pose_finite(const carm_pose *pose, int with_source) {
  int i, j, ok = 1;
  for (i = 0; i < 3; ++i) {
    for (j = 0; j < 3; ++j) ok &= isfinite(pose->R[i][j]) != 0;
    ok &= isfinite(pose->t[i]) != 0;
    if (with_source) ok &= isfinite(pose->source_w[i]) != 0;
  }
  return ok;
}

#endif
