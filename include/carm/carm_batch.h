/* carm runtime: evaluation of many console read-outs in one call (structure of arrays in,
 * one array per output). Include after or instead of carm.h; same rules: ISO C99, no heap,
 * no stdio, pure and reentrant; the float build's symbols end in _f32.
 */
#ifndef CARM_CARM_BATCH_H
#define CARM_CARM_BATCH_H

#include "carm/carm.h"

#ifdef __cplusplus
extern "C" {
#endif

#ifdef CARM_SINGLE_PRECISION
#define carm_eval_batch carm_eval_batch_f32
#define carm_batch_out carm_batch_out_f32
#endif

/* Where carm_eval_batch writes. Each pointer is an array of n entries (entry i belongs to
 * read-out i), or NULL: that output is not written. Entry layouts are carm_pose's (row-major
 * K, R, P), so that a NumPy array of shape (n, 3, 4) is exactly P. */
typedef struct carm_batch_out {
  carm_real (*K)[3][3];
  carm_real (*R)[3][3];
  carm_real (*t)[3];
  carm_real (*P)[3][4];
  carm_real (*source_w)[3];
  carm_real (*detector_centre_w)[3];
  uint32_t *flags;      /* CARM_FLAG_* */
  carm_status *status;  /* carm_eval's status for read-out i */
} carm_batch_out;

/* carm_eval at n read-outs (alpha_deg[i], beta_deg[i], sid_mm[i]).
 *
 * Output:
 *   out   not NULL; its non-NULL arrays get, for each i, exactly what carm_eval(m,
 *         alpha_deg[i], beta_deg[i], sid_mm[i], &pose) gives (bit for bit: the same code),
 *         when that read-out is answered; zeros (and flags 0) when it is not, so no entry
 *         is ever NaN or infinite. status[i] is carm_eval's status either way.
 * Inputs:
 *   m                  a model loaded by carm_load; not NULL.
 *   n                  number of read-outs; 0 is allowed (nothing is written).
 *   alpha_deg, beta_deg, sid_mm   arrays of n values; NULL only when n is 0.
 *
 * Every read-out is evaluated, also after one that is not answered.
 *
 * Returns:
 *   CARM_OK                 every read-out answered
 *   CARM_ERR_NULL_ARGUMENT  m or out is NULL, or an input array is NULL with n > 0
 *                           (nothing written)
 *   CARM_ERR_NOT_LOADED     m is not a loaded model (nothing written)
 *   otherwise the status of the first read-out (lowest i) not answered:
 *   CARM_ERR_NONFINITE_INPUT, CARM_ERR_SID_NOT_CALIBRATED or CARM_ERR_NONFINITE_RESULT.
 * Cost: the sines and cosines of each block of 16 read-outs come from one branch-free loop
 * that GCC vectorises at -O3 (no libm call, no -ffast-math); the rest is carm_eval's own
 * code, so the results are carm_eval's bits. Read-outs with a NaN / Inf input or an angle
 * of 2^52 degrees or more (2^24 in float) go through carm_eval itself. Stack: one carm_pose
 * plus 64 reals. */
CARM_WARN_UNUSED CARM_NONNULL(1, 6)
carm_status carm_eval_batch(const carm_model *m, size_t n, const carm_real *alpha_deg,
                            const carm_real *beta_deg, const carm_real *sid_mm,
                            const carm_batch_out *out);

#ifdef __cplusplus
}
#endif

#endif /* CARM_CARM_BATCH_H */
