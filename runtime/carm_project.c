/* carm_project / carm_backproject: a world point to a pixel and a pixel to a ray. Neither
 * returns CARM_OK with a non-finite number: carm_project tests each stage's results, and
 * only a non-finite one pays for finding out whether the pose or the arithmetic is to blame. */
#include "carm_internal.h"

carm_status carm_project(const carm_pose *pose, const carm_real X[3], carm_real uv[2]) {
  carm_real xc[3], u, v;
  int i;
  if (!pose || !X || !uv) return CARM_ERR_NULL_ARGUMENT;
  if (!isfinite(X[0]) || !isfinite(X[1]) || !isfinite(X[2])) return CARM_ERR_NONFINITE_INPUT;
  if (!carm__pose_intrinsics_ok(pose)) return CARM_ERR_BAD_POSE;
  for (i = 0; i < 3; ++i)
    xc[i] = pose->R[i][0] * X[0] + pose->R[i][1] * X[1] + pose->R[i][2] * X[2] + pose->t[i];
  /* each component, not their sum: (1e308, 1e308, 1e300) is a finite X_cam with a finite
   * pixel, while the sum overflows */
  if (!isfinite(xc[0]) || !isfinite(xc[1]) || !isfinite(xc[2]))
    return carm__pose_finite(pose, 0) ? CARM_ERR_NONFINITE_RESULT : CARM_ERR_BAD_POSE;
  if (!(xc[2] > 0)) return CARM_ERR_BEHIND_SOURCE;
  /* K[0][1], the skew, is 0 but for FLEX models */
  u = pose->K[0][0] * (xc[0] / xc[2]) + pose->K[0][1] * (xc[1] / xc[2]) + pose->K[0][2];
  v = pose->K[1][1] * (xc[1] / xc[2]) + pose->K[1][2];
  if (!isfinite(u) || !isfinite(v)) return CARM_ERR_NONFINITE_RESULT;
  uv[0] = u;
  uv[1] = v;
  return CARM_OK;
}

carm_status carm_backproject(const carm_pose *pose, const carm_real uv[2], carm_real origin_w[3],
                             carm_real dir_w[3]) {
  carm_real d[3], w[3], s, n;
  int i;
  if (!pose || !uv || !origin_w || !dir_w) return CARM_ERR_NULL_ARGUMENT;
  if (!isfinite(uv[0]) || !isfinite(uv[1])) return CARM_ERR_NONFINITE_INPUT;
  if (!carm__pose_intrinsics_ok(pose) || !carm__pose_finite(pose, 1)) return CARM_ERR_BAD_POSE;
  d[1] = (uv[1] - pose->K[1][2]) / pose->K[1][1];
  d[0] = (uv[0] - pose->K[0][2] - pose->K[0][1] * d[1]) / pose->K[0][0]; /* K^-1, skew too */
  d[2] = 1;
  if (!isfinite(d[0]) || !isfinite(d[1])) return CARM_ERR_NONFINITE_RESULT;
  /* camera -> world: R^T d */
  for (i = 0; i < 3; ++i) w[i] = pose->R[0][i] * d[0] + pose->R[1][i] * d[1] + pose->R[2][i] * d[2];
  if (!isfinite(w[0]) || !isfinite(w[1]) || !isfinite(w[2])) return CARM_ERR_NONFINITE_RESULT;
  /* scaled by the largest component, so that a far pixel (|d| ~ 1e200) does not overflow */
  s = CARM__FABS(w[0]);
  if (CARM__FABS(w[1]) > s) s = CARM__FABS(w[1]);
  if (CARM__FABS(w[2]) > s) s = CARM__FABS(w[2]);
  if (!(s > 0)) return CARM_ERR_BAD_POSE; /* R^T d = 0 with d != 0: R is singular */
  for (i = 0; i < 3; ++i) w[i] /= s;
  n = CARM__SQRT(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  for (i = 0; i < 3; ++i) {
    origin_w[i] = pose->source_w[i];
    dir_w[i] = w[i] / n;
  }
  return CARM_OK;
}
