/* carm_eval_batch: carm_eval over arrays of read-outs, each output in an array of its own.
 * The sines and cosines of a block of read-outs come from one branch-free loop over
 * structure-of-arrays buffers (carm__sincosd_fast), which GCC vectorises at -O3; the rest
 * of each evaluation is carm_eval's own code (carm__eval_sincos), so the results are
 * carm_eval's bits. */
#include "carm_internal.h"
#include "carm_sincosd.h"
#include "carm/carm_batch.h"

#include <string.h>

/* Read-outs per block: 4 x 16 reals of stack (512 bytes in double). */
#define CARM__BATCH_BLOCK 16

carm_status carm_eval_batch(const carm_model *m, size_t n, const carm_real *alpha_deg,
                            const carm_real *beta_deg, const carm_real *sid_mm,
                            const carm_batch_out *out) {
  carm_status first = CARM_OK;
  size_t base;
  const int needs_sincos = m && m->kind != CARM_KIND_PER_VIEW;
  if (!m || !out) return CARM_ERR_NULL_ARGUMENT;
  if (n > 0 && (!alpha_deg || !beta_deg || !sid_mm)) return CARM_ERR_NULL_ARGUMENT;
  if (!carm__is_loaded(m)) return CARM_ERR_NOT_LOADED;
  for (base = 0; base < n; base += CARM__BATCH_BLOCK) {
    carm_real sa[CARM__BATCH_BLOCK], ca[CARM__BATCH_BLOCK], sb[CARM__BATCH_BLOCK],
        cb[CARM__BATCH_BLOCK];
    const size_t len = n - base < CARM__BATCH_BLOCK ? n - base : CARM__BATCH_BLOCK;
    size_t k;
    /* the vectorised loop: no call, no branch. Angles the branch-free path does not
     * take (NaN, Inf, |x| >= CARM__SINCOSD_FAST_MAX) give meaningless values here, which
     * the loop below does not use: those read-outs go through carm_eval. */
    if (needs_sincos)
      for (k = 0; k < len; ++k) {
        carm__sincosd_fast(alpha_deg[base + k], &sa[k], &ca[k]);
        carm__sincosd_fast(beta_deg[base + k], &sb[k], &cb[k]);
      }
    for (k = 0; k < len; ++k) {
      const size_t i = base + k;
      const carm_real a = alpha_deg[i], b = beta_deg[i], sid = sid_mm[i];
      carm_pose p;
      carm_status s;
      /* the block's sines and cosines are carm_eval's exactly when it would take the same
       * branch-free path: finite inputs, angles below CARM__SINCOSD_FAST_MAX */
      if (needs_sincos && CARM__FABS(a) < CARM__SINCOSD_FAST_MAX &&
          CARM__FABS(b) < CARM__SINCOSD_FAST_MAX && isfinite(sid))
        s = carm__eval_sincos(m, a, b, sid, sa[k], ca[k], sb[k], cb[k], &p);
      else
        s = carm_eval(m, a, b, sid, &p);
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
  }
  return first;
}
