/* carm_project / carm_backproject: a world point to a pixel and a pixel to a ray. */
#include "carm_internal.h"

static int pose_ok(const carm_pose *pose) {
  const carm_real fx = pose->K[0][0], fy = pose->K[1][1];
  return isfinite(fx) && isfinite(fy) && fx > 0 && fy > 0 && isfinite(pose->K[0][2]) &&
         isfinite(pose->K[1][2]);
}

carm_status carm_project(const carm_pose *pose, const carm_real X[3], carm_real uv[2]) {
  carm_real xc[3];
  int i;
  if (!pose || !X || !uv) return CARM_ERR_NULL_ARGUMENT;
  if (!isfinite(X[0]) || !isfinite(X[1]) || !isfinite(X[2])) return CARM_ERR_NONFINITE_INPUT;
  if (!pose_ok(pose)) return CARM_ERR_BAD_POSE;
  for (i = 0; i < 3; ++i)
    xc[i] = pose->R[i][0] * X[0] + pose->R[i][1] * X[1] + pose->R[i][2] * X[2] + pose->t[i];
  if (!(xc[2] > 0)) return CARM_ERR_BEHIND_SOURCE;
  uv[0] = pose->K[0][0] * (xc[0] / xc[2]) + pose->K[0][2];
  uv[1] = pose->K[1][1] * (xc[1] / xc[2]) + pose->K[1][2];
  return CARM_OK;
}

carm_status carm_backproject(const carm_pose *pose, const carm_real uv[2], carm_real origin_w[3],
                             carm_real dir_w[3]) {
  carm_real d[3], w[3], n;
  int i;
  if (!pose || !uv || !origin_w || !dir_w) return CARM_ERR_NULL_ARGUMENT;
  if (!isfinite(uv[0]) || !isfinite(uv[1])) return CARM_ERR_NONFINITE_INPUT;
  if (!pose_ok(pose)) return CARM_ERR_BAD_POSE;
  d[0] = (uv[0] - pose->K[0][2]) / pose->K[0][0];
  d[1] = (uv[1] - pose->K[1][2]) / pose->K[1][1];
  d[2] = 1;
  /* camera -> world: R^T d */
  for (i = 0; i < 3; ++i) w[i] = pose->R[0][i] * d[0] + pose->R[1][i] * d[1] + pose->R[2][i] * d[2];
  n = CARM__SQRT(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  if (!(n > 0) || !isfinite(n)) return CARM_ERR_BAD_POSE;
  for (i = 0; i < 3; ++i) {
    origin_w[i] = pose->source_w[i];
    dir_w[i] = w[i] / n;
  }
  return CARM_OK;
}
