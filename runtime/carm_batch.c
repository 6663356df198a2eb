/* carm_eval_batch: carm_eval over arrays of read-outs, each output in an array of its own. */
#include "carm_internal.h"
#include "carm/carm_batch.h"

#include <string.h>

carm_status carm_eval_batch(const carm_model *m, size_t n, const carm_real *alpha_deg,
                            const carm_real *beta_deg, const carm_real *sid_mm,
                            const carm_batch_out *out) {
  carm_status first = CARM_OK;
  size_t i;
  if (!m || !out) return CARM_ERR_NULL_ARGUMENT;
  if (n > 0 && (!alpha_deg || !beta_deg || !sid_mm)) return CARM_ERR_NULL_ARGUMENT;
  if (!carm__is_loaded(m)) return CARM_ERR_NOT_LOADED;
  for (i = 0; i < n; ++i) {
    carm_pose p;
    const carm_status s = carm_eval(m, alpha_deg[i], beta_deg[i], sid_mm[i], &p);
    if (s != CARM_OK) {
      memset(&p, 0, sizeof p); /* a failed read-out reads as zeros, never NaN */
      if (first == CARM_OK) first = s;
    }
    /* memcpy of whole entries: the layouts are carm_pose's */
    if (out->K) memcpy(out->K[i], p.K, sizeof p.K);
    if (out->R) memcpy(out->R[i], p.R, sizeof p.R);
    if (out->t) memcpy(out->t[i], p.t, sizeof p.t);
    if (out->P) memcpy(out->P[i], p.P, sizeof p.P);
    if (out->source_w) memcpy(out->source_w[i], p.source_w, sizeof p.source_w);
    if (out->detector_centre_w)
      memcpy(out->detector_centre_w[i], p.detector_centre_w, sizeof p.detector_centre_w);
    if (out->flags) out->flags[i] = p.flags;
    if (out->status) out->status[i] = s;
  }
  return first;
}
