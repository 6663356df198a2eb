/* carm runtime: the matrices a renderer takes, from a carm_pose. Include after or instead of
 * carm.h; same rules: ISO C99, no heap, no stdio, pure and reentrant; the float build's
 * symbols end in _f32. docs/runtime.md, "Renderer helpers", derives every mapping.
 *
 * Layouts. carm_pose is row-major (P[row][col]). The helpers below write column-major
 * arrays, as OpenGL (glUniformMatrix4fv with transpose GL_FALSE) and GLM take them: entry
 * (row r, column c) of a matrix with `rows` rows is out[c * rows + r].
 *
 * Frames. carm's camera frame has x along u (right), y along v (down), z from the source
 * towards the detector; pixel (0, 0) is the centre of the top-left pixel. OpenGL's eye
 * frame has y up and looks down -z; its window origin is the bottom-left corner of the
 * bottom-left pixel, whose centre is (0.5, 0.5). So, for a W x H image:
 *   eye   = diag(1, -1, -1) X_cam                          (carm_gl_view)
 *   x_win = u + 0.5,  y_win = H - (v + 0.5)                 (glViewport(0, 0, W, H))
 *   ndc_x = 2 (u + 0.5) / W - 1,  ndc_y = 1 - 2 (v + 0.5) / H
 */
#ifndef CARM_CARM_RENDER_H
#define CARM_CARM_RENDER_H

#include "carm/carm.h"

#ifdef __cplusplus
extern "C" {
#endif

#ifdef CARM_SINGLE_PRECISION
#define carm_colmajor carm_colmajor_f32
#define carm_gl_view carm_gl_view_f32
#define carm_gl_projection carm_gl_projection_f32
#define carm_project_batch carm_project_batch_f32
#endif

/* Column-major copies of the pose's matrices.
 * Outputs (each may be NULL: not written; written only on CARM_OK):
 *   K[9]    K, 3 x 3 (GLM mat3).
 *   Rt[16]  [R t; 0 0 0 1], 4 x 4 (GLM mat4): world mm -> carm's camera frame (y down,
 *           z forward). Not OpenGL's eye frame: see carm_gl_view.
 *   P[12]   P, 3 rows x 4 columns (GLM mat4x3, which has 4 columns of 3).
 * Input: pose not NULL.
 * Returns CARM_OK, CARM_ERR_NULL_ARGUMENT (pose), CARM_ERR_BAD_POSE (an entry of K, R, t or
 * P is not finite). */
CARM_WARN_UNUSED CARM_NONNULL(1)
carm_status carm_colmajor(const carm_pose *pose, carm_real K[9], carm_real Rt[16],
                          carm_real P[12]);

/* OpenGL's view matrix: world mm -> eye frame (x right, y up, looking down -z),
 * diag(1, -1, -1, 1) [R t; 0 0 0 1], column-major 4 x 4.
 * Output: out[16], not NULL, written only on CARM_OK. Input: pose not NULL.
 * Returns CARM_OK, CARM_ERR_NULL_ARGUMENT, CARM_ERR_BAD_POSE (R or t not finite). */
CARM_WARN_UNUSED CARM_NONNULL(1, 2)
carm_status carm_gl_view(const carm_pose *pose, carm_real out[16]);

/* OpenGL's projection matrix (eye -> clip), column-major 4 x 4, for a viewport
 * glViewport(0, 0, width, height) over the whole image. With clip = Proj View X~ (View from
 * carm_gl_view) and the viewport, a world point lands at window (u + 0.5, H - (v + 0.5)),
 * (u, v) = carm_project's pixel, and its depth is OpenGL's default: ndc_z = -1 at camera
 * z = near_mm, +1 at z = far_mm (glDepthRange(0, 1): window depth 0 .. 1). With fx =
 * K[0][0], fy = K[1][1], s = K[0][1] (the skew, FLEX models only), (u0, v0) = (K[0][2],
 * K[1][2]), n = near_mm, f = far_mm:
 *
 *   [ 2 fx / W   -2 s / W   1 - 2 (u0 + 0.5) / W   0                ]
 *   [ 0          2 fy / H   2 (v0 + 0.5) / H - 1   0                ]
 *   [ 0          0          -(f + n) / (f - n)     -2 f n / (f - n) ]
 *   [ 0          0          -1                     0                ]
 *
 * Output: out[16], not NULL, written only on CARM_OK.
 * Inputs: pose not NULL; width, height the image in pixels (carm_info.image_width /
 *   image_height), > 0; near_mm, far_mm distances along the camera z axis, mm,
 *   0 < near_mm < far_mm (e.g. 100 and the SID plus a margin).
 * Returns CARM_OK, CARM_ERR_NULL_ARGUMENT, CARM_ERR_BAD_POSE (as carm_project: fx, fy not
 * finite and > 0, or the skew, u0, v0 not finite), CARM_ERR_NONFINITE_INPUT (near or far NaN or
 * infinite), CARM_ERR_BAD_VALUE (width or height 0, near <= 0 or far <= near),
 * CARM_ERR_NONFINITE_RESULT (an entry overflows: far near 1e308). */
CARM_WARN_UNUSED CARM_NONNULL(1, 6)
carm_status carm_gl_projection(const carm_pose *pose, uint32_t width, uint32_t height,
                               carm_real near_mm, carm_real far_mm, carm_real out[16]);

/* Where n world points fall, and which of them fall on the image.
 * Outputs (arrays of n entries; NULL only when n is 0, except status):
 *   uv[i]        carm_project's pixel for X[i] (bit for bit: it is called) when that point
 *                projects; (0, 0) when it does not (never NaN: read in_image or status).
 *   in_image[i]  1 when X[i] projects (finite, in front of the source plane: camera z > 0)
 *                and lands on a pixel of the width x height image: -0.5 <= u < W - 0.5 and
 *                -0.5 <= v < H - 0.5, the pixels' area with carm's pixel-centre origin,
 *                half-open so that each point belongs to one pixel (round(u), round(v))
 *                with ties up (docs/conventions.md). 0 otherwise.
 *   status[i]    may be NULL; carm_project's status for X[i]: CARM_OK,
 *                CARM_ERR_NONFINITE_INPUT, CARM_ERR_BEHIND_SOURCE or
 *                CARM_ERR_NONFINITE_RESULT.
 * Inputs: pose not NULL; width, height > 0 (carm_info.image_width / image_height);
 *   X[n][3] world points, mm.
 * Returns CARM_OK (whether or not each point projects), CARM_ERR_NULL_ARGUMENT,
 * CARM_ERR_BAD_POSE (K as for carm_project, or R or t not finite; checked once, before any
 * point), CARM_ERR_BAD_VALUE (width or height 0); nothing is written on an error. */
CARM_WARN_UNUSED CARM_NONNULL(1)
carm_status carm_project_batch(const carm_pose *pose, uint32_t width, uint32_t height,
                               const carm_real (*X)[3], size_t n, carm_real (*uv)[2],
                               uint8_t *in_image, carm_status *status);

#ifdef __cplusplus
}
#endif

#endif /* CARM_CARM_RENDER_H */
