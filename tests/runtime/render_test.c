/* Tests of the renderer helpers (carm_render.h) and the batch evaluation (carm_batch.h),
 * against truth they do not compute: carm_eval / carm_project called one by one, OpenGL's
 * own formulas (glFrustum's matrix, the glViewport transform) written out here, and
 * hand-made poses whose pixels are exact in binary. Built for both precisions. */
#define CARM_NO_ATTRIBUTES 1 /* the tests pass NULL on purpose */
#include "carm/carm.h"
#include "carm/carm_batch.h"
#include "carm/carm_render.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "blob_builder.h"
#include "check.h"

/* Pixels through the clip matrices vs carm_project: in double both routes round at ~1e-13
 * relative of ~1e3 px; in float ~1e-7 relative, with the clip route's extra products. */
#ifdef CARM_SINGLE_PRECISION
#define TOL_GL_PX TOL_F32_PX
#define TOL_GL_NDC 1e-4
#else
#define TOL_GL_PX TOL_PX
#define TOL_GL_NDC 1e-12
#endif

/* x / z overflows carm_real for X = (BIG, 0, 1 / BIG) */
#ifdef CARM_SINGLE_PRECISION
#define BIG 1e30f
#else
#define BIG 1e300
#endif

static uint8_t buf[TB_CAPACITY];
static tb_model spec;

/* runtime/carm_sincosd.h's CARM__SINCOSD_FAST_MAX: angles from here on take fmod */
#ifdef CARM_SINGLE_PRECISION
#define CARM__TEST_FAST_MAX 16777216.0f
#else
#define CARM__TEST_FAST_MAX 4503599627370496.0
#endif

static carm_status load_kind(carm_model *m, uint32_t kind) {
  size_t bad = 0, n;
  tb_default(&spec, kind);
  n = tb_write(&spec, buf, sizeof buf, NULL);
  return n ? carm_load(m, buf, n, &bad) : CARM_ERR_LIMIT;
}

/* A pose whose pixels are exact in binary: f = 1024, (u0, v0) = (511.5, 383.5), R = I,
 * t = 0, so X = (x, y, 1024) lands at (x + 511.5, y + 383.5). */
static void exact_pose(carm_pose *p) {
  int i, j;
  memset(p, 0, sizeof *p);
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j) p->R[i][j] = i == j ? 1 : 0;
  p->K[0][0] = p->K[1][1] = 1024;
  p->K[0][2] = (carm_real)511.5;
  p->K[1][2] = (carm_real)383.5;
  p->K[2][2] = 1;
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j) p->P[i][j] = p->K[i][j];
}

/* ---- column-major copies --------------------------------------------------------------- */

static void test_colmajor(void) {
  carm_model m;
  carm_pose pose;
  carm_real K[9], Rt[16], P[12];
  int r, c;
  if (!CHECK(load_kind(&m, CARM_KIND_M3) == CARM_OK)) return;
  if (!CHECK(carm_eval(&m, 23, -11, 1100, &pose) == CARM_OK)) return;
  CHECK(carm_colmajor(&pose, K, Rt, P) == CARM_OK);
  for (r = 0; r < 3; ++r) {
    for (c = 0; c < 3; ++c) CHECK(K[c * 3 + r] == pose.K[r][c]);
    for (c = 0; c < 4; ++c) CHECK(P[c * 3 + r] == pose.P[r][c]);
    for (c = 0; c < 3; ++c) CHECK(Rt[c * 4 + r] == pose.R[r][c]);
    CHECK(Rt[12 + r] == pose.t[r]);
  }
  CHECK(Rt[3] == 0 && Rt[7] == 0 && Rt[11] == 0 && Rt[15] == 1);
  /* each output optional */
  CHECK(carm_colmajor(&pose, NULL, NULL, P) == CARM_OK);
  CHECK(carm_colmajor(NULL, K, Rt, P) == CARM_ERR_NULL_ARGUMENT);
  P[0] = 7;
  pose.P[2][3] = (carm_real)NAN;
  CHECK(carm_colmajor(&pose, NULL, NULL, P) == CARM_ERR_BAD_POSE);
  CHECK(P[0] == 7); /* untouched on an error */
  pose.P[2][3] = 0;
  pose.t[1] = (carm_real)INFINITY;
  CHECK(carm_colmajor(&pose, K, NULL, NULL) == CARM_ERR_BAD_POSE);
}

/* ---- OpenGL view and projection -------------------------------------------------------- */

/* y = M x for a column-major 4 x 4 M, in double: the renderer's own multiplication */
static void mul4(const carm_real M[16], const double x[4], double y[4]) {
  int r, c;
  for (r = 0; r < 4; ++r) {
    y[r] = 0;
    for (c = 0; c < 4; ++c) y[r] += (double)M[c * 4 + r] * x[c];
  }
}

/* glFrustum(l, r, b, t, n, f)'s matrix as the OpenGL 2.1 reference page gives it, row r,
 * column c: an independent construction of the projection from the frustum's edges. */
static double frustum(double l, double rt, double b, double t, double n, double f, int r, int c) {
  const double M[4][4] = {{2 * n / (rt - l), 0, (rt + l) / (rt - l), 0},
                          {0, 2 * n / (t - b), (t + b) / (t - b), 0},
                          {0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)},
                          {0, 0, -1, 0}};
  return M[r][c];
}

static void test_gl(void) {
  const uint32_t W = 1024, H = 768; /* tb_default's image */
  const double n = 100, f = 2000;
  carm_model m;
  carm_pose pose;
  carm_real V[16], Pr[16];
  int k, r, c;
  if (!CHECK(load_kind(&m, CARM_KIND_M3) == CARM_OK)) return;
  for (k = 0; k < 3; ++k) {
    const double alpha = -40.0 + 37.0 * k, beta = 25.0 - 20.0 * k, sid = 950.0 + 100.0 * k;
    int ix, iy, iz;
    if (!CHECK(carm_eval(&m, (carm_real)alpha, (carm_real)beta, (carm_real)sid, &pose) == CARM_OK))
      continue;
    if (!CHECK(carm_gl_view(&pose, V) == CARM_OK)) continue;
    if (!CHECK(carm_gl_projection(&pose, W, H, (carm_real)n, (carm_real)f, Pr) == CARM_OK)) continue;
    /* the projection is glFrustum's for the frustum through the image's outer pixel edges
     * (-0.5 and W - 0.5, -0.5 and H - 0.5) at the near plane */
    {
      const double fx = pose.K[0][0], fy = pose.K[1][1], u0 = pose.K[0][2], v0 = pose.K[1][2];
      const double l = n * (-0.5 - u0) / fx, rt = n * (W - 0.5 - u0) / fx;
      const double b = -n * (H - 0.5 - v0) / fy, t = n * (0.5 + v0) / fy;
      for (r = 0; r < 4; ++r)
        for (c = 0; c < 4; ++c)
          CHECK_NEAR(Pr[c * 4 + r], frustum(l, rt, b, t, n, f, r, c),
                     TOL_GL_NDC * (1 + fabs(frustum(l, rt, b, t, n, f, r, c))));
    }
    /* world points of the field of view at three depths: the clip route + glViewport lands
     * on carm_project's pixel */
    for (ix = 0; ix < 5; ++ix)
      for (iy = 0; iy < 5; ++iy)
        for (iz = 0; iz < 3; ++iz) {
          const carm_real uv_in[2] = {(carm_real)(-0.5 + ix * (W / 4.0)),
                                      (carm_real)(-0.5 + iy * (H / 4.0))};
          carm_real o[3], d[3], X[3], uv[2];
          double Xh[4], eye[4], clip[4], xw, yw;
          const double depth = 300.0 + 250.0 * iz;
          int i;
          if (!CHECK(carm_backproject(&pose, uv_in, o, d) == CARM_OK)) continue;
          for (i = 0; i < 3; ++i) X[i] = (carm_real)(o[i] + depth * d[i]);
          if (!CHECK(carm_project(&pose, X, uv) == CARM_OK)) continue;
          for (i = 0; i < 3; ++i) Xh[i] = X[i];
          Xh[3] = 1;
          mul4(V, Xh, eye);
          mul4(Pr, eye, clip);
          CHECK(clip[3] > 0);
          xw = (clip[0] / clip[3] + 1) * W / 2; /* glViewport(0, 0, W, H) */
          yw = (clip[1] / clip[3] + 1) * H / 2;
          CHECK_NEAR(xw - 0.5, uv[0], TOL_GL_PX);
          CHECK_NEAR(H - yw - 0.5, uv[1], TOL_GL_PX);
          CHECK(clip[2] / clip[3] > -1 && clip[2] / clip[3] < 1);
          /* the eye frame looks down -z, y up: eye = (x_cam, -y_cam, -z_cam) */
          {
            double xc[3];
            for (i = 0; i < 3; ++i)
              xc[i] = pose.R[i][0] * Xh[0] + pose.R[i][1] * Xh[1] + pose.R[i][2] * Xh[2] + pose.t[i];
            CHECK_NEAR(eye[0], xc[0], TOL_GL_PX);
            CHECK_NEAR(eye[1], -xc[1], TOL_GL_PX);
            CHECK_NEAR(eye[2], -xc[2], TOL_GL_PX);
          }
        }
  }
  /* depth: ndc_z = -1 at camera z = near, +1 at far (hand-made pose, R = I, t = 0) */
  exact_pose(&pose);
  CHECK(carm_gl_view(&pose, V) == CARM_OK);
  CHECK(carm_gl_projection(&pose, W, H, (carm_real)n, (carm_real)f, Pr) == CARM_OK);
  {
    const double at_near[4] = {0, 0, n, 1}, at_far[4] = {0, 0, f, 1};
    double eye[4], clip[4];
    mul4(V, at_near, eye);
    mul4(Pr, eye, clip);
    CHECK_NEAR(clip[2] / clip[3], -1, TOL_GL_NDC);
    mul4(V, at_far, eye);
    mul4(Pr, eye, clip);
    CHECK_NEAR(clip[2] / clip[3], 1, TOL_GL_NDC);
  }
  /* errors, output untouched */
  Pr[0] = 7;
  CHECK(carm_gl_projection(&pose, W, H, 0, (carm_real)f, Pr) == CARM_ERR_BAD_VALUE);
  CHECK(carm_gl_projection(&pose, W, H, -1, (carm_real)f, Pr) == CARM_ERR_BAD_VALUE);
  CHECK(carm_gl_projection(&pose, W, H, (carm_real)f, (carm_real)f, Pr) == CARM_ERR_BAD_VALUE);
  CHECK(carm_gl_projection(&pose, 0, H, (carm_real)n, (carm_real)f, Pr) == CARM_ERR_BAD_VALUE);
  CHECK(carm_gl_projection(&pose, W, 0, (carm_real)n, (carm_real)f, Pr) == CARM_ERR_BAD_VALUE);
  CHECK(carm_gl_projection(&pose, W, H, (carm_real)NAN, (carm_real)f, Pr) ==
        CARM_ERR_NONFINITE_INPUT);
  CHECK(carm_gl_projection(&pose, W, H, (carm_real)n, (carm_real)INFINITY, Pr) ==
        CARM_ERR_NONFINITE_INPUT);
  CHECK(carm_gl_projection(NULL, W, H, (carm_real)n, (carm_real)f, Pr) == CARM_ERR_NULL_ARGUMENT);
  CHECK(carm_gl_projection(&pose, W, H, (carm_real)n, (carm_real)f, NULL) ==
        CARM_ERR_NULL_ARGUMENT);
  pose.K[0][0] = 0;
  CHECK(carm_gl_projection(&pose, W, H, (carm_real)n, (carm_real)f, Pr) == CARM_ERR_BAD_POSE);
  pose.K[0][0] = 1024;
  pose.K[1][2] = (carm_real)NAN;
  CHECK(carm_gl_projection(&pose, W, H, (carm_real)n, (carm_real)f, Pr) == CARM_ERR_BAD_POSE);
  CHECK(Pr[0] == 7);
  V[0] = 7;
  pose.R[1][1] = (carm_real)NAN;
  CHECK(carm_gl_view(&pose, V) == CARM_ERR_BAD_POSE);
  CHECK(carm_gl_view(NULL, V) == CARM_ERR_NULL_ARGUMENT);
  CHECK(V[0] == 7);
  /* an overflowing entry: far + near beyond the largest carm_real */
  exact_pose(&pose);
#ifdef CARM_SINGLE_PRECISION
  CHECK(carm_gl_projection(&pose, W, H, (carm_real)3e38, (carm_real)3.4e38, Pr) ==
        CARM_ERR_NONFINITE_RESULT);
#else
  CHECK(carm_gl_projection(&pose, W, H, 1e308, 1.7e308, Pr) == CARM_ERR_NONFINITE_RESULT);
#endif
}

/* ---- batch projection ------------------------------------------------------------------ */

static void test_project_batch(void) {
  const uint32_t W = 1024, H = 768;
  /* (x, y, z) with z = 1024 land on (x + 511.5, y + 383.5) exactly */
  static const carm_real X[][3] = {
      {-512, 0, 1024},     /* u = -0.5: the left edge, inside */
      {512, 0, 1024},      /* u = W - 0.5: the right edge, outside (half-open) */
      {511.75, 0, 1024},   /* u = 1023.25: inside */
      {0, -384, 1024},     /* v = -0.5: inside */
      {0, 384, 1024},      /* v = H - 0.5: outside */
      {0, 383.75, 1024},   /* v = 767.25: inside */
      {-512.25, 0, 1024},  /* u = -0.75: outside */
      {0, 0, 0},           /* on the source plane: behind */
      {0, 0, -1024},       /* behind the source, would land on the image centre */
      {0, 0, 1024},        /* the principal point */
      {0, 0, 0},           /* replaced by a NaN below */
      {BIG, 0, 1 / BIG},   /* in front, but the pixel overflows */
      {40000, 0, 1024},    /* far right, off the image */
  };
  enum { N = sizeof X / sizeof X[0] };
  static const uint8_t want_in[N] = {1, 0, 1, 1, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  static const carm_status want_s[N] = {
      CARM_OK, CARM_OK, CARM_OK, CARM_OK, CARM_OK, CARM_OK, CARM_OK, CARM_ERR_BEHIND_SOURCE,
      CARM_ERR_BEHIND_SOURCE, CARM_OK, CARM_ERR_NONFINITE_INPUT, CARM_ERR_NONFINITE_RESULT,
      CARM_OK};
  carm_real pts[N][3], uv[N][2];
  uint8_t in[N];
  carm_status st[N];
  carm_pose pose;
  carm_model m;
  int i, k;
  memcpy(pts, X, sizeof pts);
  pts[10][1] = (carm_real)NAN;
  exact_pose(&pose);
  CHECK(carm_project_batch(&pose, W, H, (const carm_real(*)[3])pts, N, uv, in, st) == CARM_OK);
  for (i = 0; i < N; ++i) {
    carm_real one[2];
    const carm_status s = carm_project(&pose, pts[i], one);
    if (!check_report(in[i] == want_in[i] && st[i] == want_s[i] && s == st[i], __FILE__,
                      __LINE__, "batch point"))
      printf("     point %d: in %d status %s, carm_project %s\n", i, in[i],
             carm_status_name(st[i]), carm_status_name(s));
    if (s == CARM_OK)
      CHECK(memcmp(one, uv[i], sizeof one) == 0); /* bit for bit */
    else
      CHECK(uv[i][0] == 0 && uv[i][1] == 0);
  }
  CHECK(uv[0][0] == (carm_real)-0.5 && uv[1][0] == (carm_real)1023.5); /* the borders, exact */
  CHECK(uv[3][1] == (carm_real)-0.5 && uv[4][1] == (carm_real)767.5);
  /* status optional; n = 0 with NULL arrays */
  CHECK(carm_project_batch(&pose, W, H, (const carm_real(*)[3])pts, N, uv, in, NULL) == CARM_OK);
  CHECK(carm_project_batch(&pose, W, H, NULL, 0, NULL, NULL, NULL) == CARM_OK);
  /* whole-call errors write nothing */
  in[0] = 9;
  CHECK(carm_project_batch(NULL, W, H, (const carm_real(*)[3])pts, N, uv, in, st) ==
        CARM_ERR_NULL_ARGUMENT);
  CHECK(carm_project_batch(&pose, W, H, (const carm_real(*)[3])pts, N, uv, NULL, st) ==
        CARM_ERR_NULL_ARGUMENT);
  CHECK(carm_project_batch(&pose, 0, H, (const carm_real(*)[3])pts, N, uv, in, st) ==
        CARM_ERR_BAD_VALUE);
  pose.t[2] = (carm_real)NAN;
  CHECK(carm_project_batch(&pose, W, H, (const carm_real(*)[3])pts, N, uv, in, st) ==
        CARM_ERR_BAD_POSE);
  pose.t[2] = 0;
  pose.K[1][1] = 0; /* negative is a mirrored read-out (docs/runtime.md); 0 is no camera */
  CHECK(carm_project_batch(&pose, W, H, (const carm_real(*)[3])pts, N, uv, in, st) ==
        CARM_ERR_BAD_POSE);
  CHECK(in[0] == 9);
  /* an evaluated pose: identical to carm_project point by point, in_image by definition */
  if (!CHECK(load_kind(&m, CARM_KIND_M2) == CARM_OK)) return;
  for (k = 0; k < 4; ++k) {
    if (!CHECK(carm_eval(&m, (carm_real)(-60 + 40 * k), (carm_real)(10 * k - 15), 1000, &pose) ==
               CARM_OK))
      continue;
    for (i = 0; i < N; ++i) { /* points around the isocentre, some far off the beam */
      pts[i][0] = (carm_real)(97.0 * (i % 5) - 200);
      pts[i][1] = (carm_real)(61.0 * (i % 7) - 180);
      pts[i][2] = (carm_real)(150.0 * (i % 3) - 150);
    }
    CHECK(carm_project_batch(&pose, W, H, (const carm_real(*)[3])pts, N, uv, in, st) == CARM_OK);
    for (i = 0; i < N; ++i) {
      carm_real one[2];
      const carm_status s = carm_project(&pose, pts[i], one);
      CHECK(s == st[i]);
      if (s == CARM_OK) {
        CHECK(memcmp(one, uv[i], sizeof one) == 0);
        CHECK(in[i] == (one[0] >= -0.5 && one[0] < W - 0.5 && one[1] >= -0.5 && one[1] < H - 0.5));
      }
    }
  }
}

/* ---- batch evaluation ------------------------------------------------------------------ */

static void test_eval_batch(void) {
  /* M1 at sid 1000 only: read-out 3 is NaN, 5 at another SID, 6 far from a view and
   * outside the domain (beta 50 > 45) */
  static const double a[] = {-30, 0, 30, 0, 12.5, 0, 80, -30.2};
  static const double b[] = {0, 10, 20, 5, -7, 10, 50, 0.1};
  static const double s[] = {1000, 1000, 1000, 1000, 1000, 2000, 1000, 1000.2};
  enum { N = sizeof a / sizeof a[0] };
  carm_real alpha[N], beta[N], sid[N];
  carm_real K[N][3][3], R[N][3][3], t[N][3], P[N][3][4], src[N][3], det[N][3];
  uint32_t flags[N];
  carm_status st[N];
  carm_batch_out out;
  carm_model m;
  int i, any_flag = 0;
  for (i = 0; i < N; ++i) {
    alpha[i] = (carm_real)a[i];
    beta[i] = (carm_real)b[i];
    sid[i] = (carm_real)s[i];
  }
  beta[3] = (carm_real)NAN;
  out.K = K;
  out.R = R;
  out.t = t;
  out.P = P;
  out.source_w = src;
  out.detector_centre_w = det;
  out.flags = flags;
  out.status = st;
  if (!CHECK(load_kind(&m, CARM_KIND_M1) == CARM_OK)) return;
  /* the first failure's status, all read-outs evaluated */
  CHECK(carm_eval_batch(&m, N, alpha, beta, sid, &out) == CARM_ERR_NONFINITE_INPUT);
  for (i = 0; i < N; ++i) {
    carm_pose p;
    const carm_status want = carm_eval(&m, alpha[i], beta[i], sid[i], &p);
    CHECK(st[i] == want);
    if (want == CARM_OK) { /* bit for bit */
      CHECK(memcmp(K[i], p.K, sizeof p.K) == 0 && memcmp(R[i], p.R, sizeof p.R) == 0);
      CHECK(memcmp(t[i], p.t, sizeof p.t) == 0 && memcmp(P[i], p.P, sizeof p.P) == 0);
      CHECK(memcmp(src[i], p.source_w, sizeof p.source_w) == 0);
      CHECK(memcmp(det[i], p.detector_centre_w, sizeof det[i]) == 0);
      CHECK(flags[i] == p.flags);
      any_flag |= (int)p.flags;
    } else {
      CHECK(P[i][0][0] == 0 && P[i][2][3] == 0 && K[i][2][2] == 0 && flags[i] == 0);
    }
  }
  CHECK_EQ_INT(st[3], CARM_ERR_NONFINITE_INPUT);
  CHECK_EQ_INT(st[5], CARM_ERR_SID_NOT_CALIBRATED);
  CHECK(any_flag == (CARM_FLAG_OUTSIDE_DOMAIN | CARM_FLAG_NOT_CALIBRATED_VIEW));
  /* without the failing read-outs: CARM_OK; only P asked for */
  beta[3] = 5;
  sid[5] = 1000;
  out.K = NULL;
  out.R = NULL;
  out.t = NULL;
  out.source_w = out.detector_centre_w = NULL;
  out.flags = NULL;
  out.status = NULL;
  CHECK(carm_eval_batch(&m, N, alpha, beta, sid, &out) == CARM_OK);
  {
    carm_pose p;
    CHECK(carm_eval(&m, alpha[3], beta[3], sid[3], &p) == CARM_OK);
    CHECK(memcmp(P[3], p.P, sizeof p.P) == 0);
  }
  /* whole-call errors */
  CHECK(carm_eval_batch(&m, 0, NULL, NULL, NULL, &out) == CARM_OK);
  CHECK(carm_eval_batch(&m, N, alpha, NULL, sid, &out) == CARM_ERR_NULL_ARGUMENT);
  CHECK(carm_eval_batch(NULL, N, alpha, beta, sid, &out) == CARM_ERR_NULL_ARGUMENT);
  CHECK(carm_eval_batch(&m, N, alpha, beta, sid, NULL) == CARM_ERR_NULL_ARGUMENT);
  P[0][0][0] = 7;
  memset(&m, 0, sizeof m);
  CHECK(carm_eval_batch(&m, N, alpha, beta, sid, &out) == CARM_ERR_NOT_LOADED);
  CHECK(P[0][0][0] == 7);
}

/* carm_eval_batch's blocked path (a vectorised sine / cosine loop over blocks of 16, then
 * carm_eval's own code) against carm_eval, bit for bit, for every model kind, over 53
 * read-outs (three full blocks and a partial one): ordinary angles, multiples of 90, angles
 * that take carm_eval's fmod reduction (beyond 2^52 in double, 2^24 in float), NaN, Inf. */
static void test_eval_batch_blocks(void) {
  static const uint32_t kinds[] = {CARM_KIND_M1, CARM_KIND_M2, CARM_KIND_M3, CARM_KIND_DUMAY,
                                   CARM_KIND_PER_VIEW};
  enum { N = 53 };
  carm_real alpha[N], beta[N], sid[N];
  carm_real K[N][3][3], R[N][3][3], t[N][3], P[N][3][4], src[N][3], det[N][3];
  uint32_t flags[N];
  carm_status st[N];
  carm_batch_out out;
  carm_model m;
  size_t kk;
  int i;
  uint32_t lcg = 777u;
  for (i = 0; i < N; ++i) {
    lcg = lcg * 1664525u + 1013904223u;
    alpha[i] = (carm_real)((double)(lcg >> 8) / 16777216.0 * 200.0 - 100.0);
    lcg = lcg * 1664525u + 1013904223u;
    beta[i] = (carm_real)((double)(lcg >> 8) / 16777216.0 * 90.0 - 45.0);
    sid[i] = (carm_real)1000;
  }
  alpha[4] = 90;
  beta[4] = -180;
  alpha[17] = (carm_real)1e30; /* fmod path in both precisions */
  beta[18] = -(carm_real)CARM__TEST_FAST_MAX;
  alpha[19] = (carm_real)CARM__TEST_FAST_MAX * 4;
  beta[33] = (carm_real)NAN;
  alpha[34] = (carm_real)INFINITY;
  sid[35] = (carm_real)NAN;
  alpha[52] = -720;
  out.K = K;
  out.R = R;
  out.t = t;
  out.P = P;
  out.source_w = src;
  out.detector_centre_w = det;
  out.flags = flags;
  out.status = st;
  for (kk = 0; kk < sizeof kinds / sizeof kinds[0]; ++kk) {
    int ok = 0, mismatches = 0;
    if (!CHECK(load_kind(&m, kinds[kk]) == CARM_OK)) continue;
    CHECK(carm_eval_batch(&m, N, alpha, beta, sid, &out) != CARM_OK); /* NaN, Inf */
    for (i = 0; i < N; ++i) {
      carm_pose p;
      const carm_status want = carm_eval(&m, alpha[i], beta[i], sid[i], &p);
      mismatches += st[i] != want;
      if (want == CARM_OK) {
        ++ok;
        mismatches += memcmp(K[i], p.K, sizeof p.K) != 0 || memcmp(R[i], p.R, sizeof p.R) != 0;
        mismatches += memcmp(t[i], p.t, sizeof p.t) != 0 || memcmp(P[i], p.P, sizeof p.P) != 0;
        mismatches += memcmp(src[i], p.source_w, sizeof p.source_w) != 0;
        mismatches += memcmp(det[i], p.detector_centre_w, sizeof det[i]) != 0;
        mismatches += flags[i] != p.flags;
      }
    }
    CHECK_EQ_INT(mismatches, 0);
    CHECK(ok >= 10); /* M1 / PER_VIEW / FIXED kinds answer at sid 1000 (the test blobs') */
    CHECK_EQ_INT(st[33], CARM_ERR_NONFINITE_INPUT);
    CHECK_EQ_INT(st[34], CARM_ERR_NONFINITE_INPUT);
    CHECK_EQ_INT(st[35], CARM_ERR_NONFINITE_INPUT);
  }
}

int main(void) {
  test_colmajor();
  test_gl();
  test_project_batch();
  test_eval_batch();
  test_eval_batch_blocks();
  CHECK_FINISH();
}
