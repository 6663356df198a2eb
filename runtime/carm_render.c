/* Renderer helpers: column-major matrices, OpenGL's view and projection, batch projection.
 * The mappings are derived in docs/runtime.md, "Renderer helpers". */
#include "carm_internal.h"
#include "carm/carm_render.h"

/* The 3x4 [R | t] with the bottom row (0, 0, 0, 1), column-major, rows scaled by sy, sz
 * (1 for carm's camera frame, -1 for OpenGL's eye frame). */
static void rigid_colmajor(const carm_pose *pose, carm_real sy, carm_real sz, carm_real out[16]) {
  int c;
  for (c = 0; c < 4; ++c) {
    const carm_real r0 = c < 3 ? pose->R[0][c] : pose->t[0];
    const carm_real r1 = c < 3 ? pose->R[1][c] : pose->t[1];
    const carm_real r2 = c < 3 ? pose->R[2][c] : pose->t[2];
    out[4 * c] = r0;
    out[4 * c + 1] = sy * r1;
    out[4 * c + 2] = sz * r2;
    out[4 * c + 3] = c < 3 ? 0 : 1;
  }
}

carm_status carm_colmajor(const carm_pose *pose, carm_real K[9], carm_real Rt[16],
                          carm_real P[12]) {
  int r, c, ok = 1;
  if (!pose) return CARM_ERR_NULL_ARGUMENT;
  for (r = 0; r < 3; ++r) {
    for (c = 0; c < 3; ++c) ok &= isfinite(pose->K[r][c]) != 0;
    for (c = 0; c < 4; ++c) ok &= isfinite(pose->P[r][c]) != 0;
  }
  if (!ok || !carm__pose_finite(pose, 0)) return CARM_ERR_BAD_POSE;
  if (K)
    for (c = 0; c < 3; ++c)
      for (r = 0; r < 3; ++r) K[3 * c + r] = pose->K[r][c];
  if (P)
    for (c = 0; c < 4; ++c)
      for (r = 0; r < 3; ++r) P[3 * c + r] = pose->P[r][c];
  if (Rt) rigid_colmajor(pose, 1, 1, Rt);
  return CARM_OK;
}

carm_status carm_gl_view(const carm_pose *pose, carm_real out[16]) {
  if (!pose || !out) return CARM_ERR_NULL_ARGUMENT;
  if (!carm__pose_finite(pose, 0)) return CARM_ERR_BAD_POSE;
  rigid_colmajor(pose, -1, -1, out);
  return CARM_OK;
}

carm_status carm_gl_projection(const carm_pose *pose, uint32_t width, uint32_t height,
                               carm_real near_mm, carm_real far_mm, carm_real out[16]) {
  carm_real m[16];
  carm_real W, H, depth;
  int i, ok = 1;
  if (!pose || !out) return CARM_ERR_NULL_ARGUMENT;
  if (!carm__pose_intrinsics_ok(pose)) return CARM_ERR_BAD_POSE;
  if (!isfinite(near_mm) || !isfinite(far_mm)) return CARM_ERR_NONFINITE_INPUT;
  if (width == 0 || height == 0 || !(near_mm > 0) || !(far_mm > near_mm))
    return CARM_ERR_BAD_VALUE;
  W = (carm_real)width;
  H = (carm_real)height;
  depth = far_mm - near_mm;
  for (i = 0; i < 16; ++i) m[i] = 0;
  m[0] = 2 * pose->K[0][0] / W;                       /* (0, 0) */
  m[4] = -2 * pose->K[0][1] / W;                      /* (0, 1): the skew (y_eye = -y_cam) */
  m[5] = 2 * pose->K[1][1] / H;                       /* (1, 1) */
  m[8] = 1 - 2 * (pose->K[0][2] + (carm_real)0.5) / W; /* (0, 2) */
  m[9] = 2 * (pose->K[1][2] + (carm_real)0.5) / H - 1; /* (1, 2) */
  m[10] = -(far_mm + near_mm) / depth;                 /* (2, 2) */
  m[11] = -1;                                          /* (3, 2) */
  m[14] = -2 * far_mm * (near_mm / depth);             /* (2, 3); near / depth first: no overflow */
  for (i = 0; i < 16; ++i) ok &= isfinite(m[i]) != 0;
  if (!ok) return CARM_ERR_NONFINITE_RESULT;
  for (i = 0; i < 16; ++i) out[i] = m[i];
  return CARM_OK;
}

carm_status carm_project_batch(const carm_pose *pose, uint32_t width, uint32_t height,
                               const carm_real (*X)[3], size_t n, carm_real (*uv)[2],
                               uint8_t *in_image, carm_status *status) {
  /* the pixels' area: [-0.5, W - 0.5) x [-0.5, H - 0.5) */
  const carm_real u_hi = (carm_real)width - (carm_real)0.5;
  const carm_real v_hi = (carm_real)height - (carm_real)0.5;
  size_t i;
  if (!pose || (n > 0 && (!X || !uv || !in_image))) return CARM_ERR_NULL_ARGUMENT;
  if (!carm__pose_intrinsics_ok(pose) || !carm__pose_finite(pose, 0)) return CARM_ERR_BAD_POSE;
  if (width == 0 || height == 0) return CARM_ERR_BAD_VALUE;
  for (i = 0; i < n; ++i) {
    carm_real p[2];
    const carm_status s = carm_project(pose, X[i], p);
    if (s == CARM_OK) {
      uv[i][0] = p[0];
      uv[i][1] = p[1];
      in_image[i] = p[0] >= (carm_real)-0.5 && p[0] < u_hi && p[1] >= (carm_real)-0.5 &&
                    p[1] < v_hi;
    } else {
      uv[i][0] = uv[i][1] = 0;
      in_image[i] = 0;
    }
    if (status) status[i] = s;
  }
  return CARM_OK;
}
