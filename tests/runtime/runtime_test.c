/* Unit tests of the runtime against geometry known by construction and against the rules of
 * docs/blob-format.md, on blobs made by the test-only encoder (blob_builder.c). Built for
 * both carm_runtime (double) and carm_runtime_f32 (float, looser geometric tolerance). */
#define CARM_NO_ATTRIBUTES 1 /* the tests pass NULL on purpose */
#include "carm/carm.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "blob_builder.h"
#include "check.h"
#include "corrupt_sweep.h"

/* Relative tolerance of identities computed two ways: 1e-12 in double; in float the
 * rotations carry ~1e-7 rounding, times lever arms of ~1e3 mm. */
#ifdef CARM_SINGLE_PRECISION
#define TOL_REL 2e-5
#else
#define TOL_REL 1e-12
#endif
#define CHECK_REL(a, b) CHECK_NEAR((a), (b), TOL_REL * (fabs((double)(b)) > 1.0 ? fabs((double)(b)) : 1.0))

static uint8_t buf[TB_CAPACITY];
static tb_model spec;

static const double PI = 3.14159265358979323846;

/* Build spec into buf and load it; returns the status, bad offset in *bad. */
static carm_status build_and_load(carm_model *m, tb_layout *lay, size_t *bad) {
  const size_t n = tb_write(&spec, buf, sizeof buf, lay);
  if (n == 0) {
    printf("builder overflow\n");
    return CARM_ERR_LIMIT;
  }
  return carm_load(m, buf, n, bad);
}

static void expect_load_error(carm_status want, size_t want_offset, size_t size, int line) {
  carm_model m;
  size_t bad = 12345;
  const carm_status got = carm_load(&m, buf, size, &bad);
  if (!check_report(got == want && bad == want_offset, __FILE__, line, "load error and offset"))
    printf("     got %s at %lu, want %s at %lu\n", carm_status_name(got), (unsigned long)bad,
           carm_status_name(want), (unsigned long)want_offset);
  else {
    carm_pose pose;
    CHECK(carm_eval(&m, 0, 0, 1000, &pose) == CARM_ERR_NOT_LOADED);
  }
}

/* ---- CRC, names, sizes ------------------------------------------------------------------ */

static void test_basics(void) {
  int s;
  CHECK(carm_crc32("123456789", 9) == 0xCBF43926u);
  CHECK(carm_crc32(NULL, 0) == 0u);
  CHECK(strcmp(carm_status_name(CARM_OK), "ok") == 0);
  CHECK(strcmp(carm_status_name((carm_status)999), "unknown") == 0);
  /* the size-forcing enumerator is not a status; both enums are 4 bytes on every target */
  CHECK(strcmp(carm_status_name(CARM__STATUS_FORCE_32BIT), "unknown") == 0);
  CHECK(sizeof(carm_status) == 4);
  CHECK(sizeof(carm_model_kind) == 4);
  for (s = 0; s <= CARM_ERR_NONFINITE_RESULT; ++s) {
    int t;
    CHECK(strcmp(carm_status_name((carm_status)s), "unknown") != 0);
    for (t = 0; t < s; ++t)
      CHECK(strcmp(carm_status_name((carm_status)s), carm_status_name((carm_status)t)) != 0);
  }
  /* stable numbers: a few pinned */
  CHECK_EQ_INT(CARM_ERR_CRC, 6);
  CHECK_EQ_INT(CARM_ERR_LIMIT, 17);
  CHECK_EQ_INT(CARM_ERR_SID_NOT_CALIBRATED, 20);
  CHECK_EQ_INT(CARM_FLAG_OUTSIDE_DOMAIN, 1);
  CHECK_EQ_INT(CARM_FLAG_NOT_CALIBRATED_VIEW, 2);
  /* the limits hold the paper's (56 views) and the demo's (112 views at two SIDs) protocols;
   * the model stays within the size docs/runtime.md gives */
  CHECK(CARM_MAX_M1_VIEWS >= 112 && CARM_MAX_PER_VIEW_VIEWS >= 112);
  CHECK(sizeof(carm_model) <= (sizeof(carm_real) == 8 ? 20480u : 10240u));
}

/* ---- version ---------------------------------------------------------------------------- */

/* The header's macros, the library's functions and the CMake project version agree
 * (tests/runtime/CMakeLists.txt passes PROJECT_VERSION*). */
static void test_version(void) {
  char text[40];
  sprintf(text, "%d.%d.%d", CARM_VERSION_MAJOR, CARM_VERSION_MINOR, CARM_VERSION_PATCH);
  CHECK(strcmp(text, CARM_TEST_PROJECT_VERSION) == 0);
  CHECK(strcmp(CARM_VERSION_STRING, CARM_TEST_PROJECT_VERSION) == 0);
  CHECK(CARM_VERSION_MAJOR == CARM_TEST_PROJECT_VERSION_MAJOR &&
        CARM_VERSION_MINOR == CARM_TEST_PROJECT_VERSION_MINOR &&
        CARM_VERSION_PATCH == CARM_TEST_PROJECT_VERSION_PATCH);
  CHECK(carm_version() == CARM_VERSION_NUMBER);
  CHECK(carm_version() == CARM_TEST_PROJECT_VERSION_MAJOR * 1000000UL +
                              CARM_TEST_PROJECT_VERSION_MINOR * 1000UL +
                              CARM_TEST_PROJECT_VERSION_PATCH);
  CHECK(strcmp(carm_version_string(), CARM_TEST_PROJECT_VERSION) == 0);
}

/* ---- geometry of the ideal model -------------------------------------------------------- */

/* The default model is ideal: isocentre at the world origin, source 800 mm from it,
 * alpha about world y, beta about world x, central ray through the isocentre, so
 *   source_w = (-800 cos b sin a, 800 sin b, -800 cos b cos a). */
static void test_ideal_geometry(void) {
  carm_model m;
  carm_pose pose;
  tb_layout lay;
  size_t bad;
  int ia, ib;
  tb_default(&spec, CARM_KIND_DUMAY);
  CHECK(build_and_load(&m, &lay, &bad) == CARM_OK);
  for (ia = -2; ia <= 2; ++ia)
    for (ib = -2; ib <= 2; ++ib) {
      const double alpha = 37.0 * ia, beta = 19.0 * ib;
      const double a = alpha * PI / 180, b = beta * PI / 180;
      const carm_real origin[3] = {0, 0, 0};
      carm_real uv[2], o[3], d[3], X[3];
      int i, j;
      if (!CHECK(carm_eval(&m, (carm_real)alpha, (carm_real)beta, 1000, &pose) == CARM_OK)) continue;
      CHECK_REL(pose.source_w[0], -800 * cos(b) * sin(a));
      CHECK_REL(pose.source_w[1], 800 * sin(b));
      CHECK_REL(pose.source_w[2], -800 * cos(b) * cos(a));
      /* R orthonormal, t = -R source, camera z towards the isocentre */
      for (i = 0; i < 3; ++i)
        for (j = 0; j < 3; ++j) {
          const double dot = pose.R[i][0] * pose.R[j][0] + pose.R[i][1] * pose.R[j][1] +
                             pose.R[i][2] * pose.R[j][2];
          CHECK_NEAR(dot, i == j ? 1.0 : 0.0, TOL_REL * 10);
        }
      for (i = 0; i < 3; ++i) {
        CHECK_REL(pose.t[i], -(pose.R[i][0] * pose.source_w[0] + pose.R[i][1] * pose.source_w[1] +
                               pose.R[i][2] * pose.source_w[2]));
        CHECK_REL(pose.R[2][i], -pose.source_w[i] / 800.0);
        /* P = K [R | t] */
        for (j = 0; j < 3; ++j)
          CHECK_REL(pose.P[i][j], pose.K[i][0] * pose.R[0][j] + pose.K[i][1] * pose.R[1][j] +
                                      pose.K[i][2] * pose.R[2][j]);
        CHECK_REL(pose.P[i][3],
                  pose.K[i][0] * pose.t[0] + pose.K[i][1] * pose.t[1] + pose.K[i][2] * pose.t[2]);
        /* the detector centre is 1200 mm (f * pitch) from the source, through the isocentre */
        CHECK_REL(pose.detector_centre_w[i], -0.5 * pose.source_w[i]);
      }
      CHECK_EQ_INT(pose.K[0][0], 4000);
      CHECK_EQ_INT(pose.flags, 0);
      /* the isocentre projects to the principal point */
      CHECK(carm_project(&pose, origin, uv) == CARM_OK);
      CHECK_NEAR(uv[0], 511.5, 1e3 * TOL_REL);
      CHECK_NEAR(uv[1], 383.5, 1e3 * TOL_REL);
      /* a pixel's ray passes through the point that projects there */
      X[0] = 50;
      X[1] = -70;
      X[2] = 20;
      CHECK(carm_project(&pose, X, uv) == CARM_OK);
      CHECK(carm_backproject(&pose, uv, o, d) == CARM_OK);
      {
        const double v[3] = {X[0] - o[0], X[1] - o[1], X[2] - o[2]};
        const double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        CHECK_NEAR(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], 1.0, 10 * TOL_REL);
        for (i = 0; i < 3; ++i) CHECK_NEAR(d[i], v[i] / len, 100 * TOL_REL);
      }
    }
  /* a point behind the source plane; on it; non-finite */
  {
    carm_real X[3] = {0, 0, -900}, uv[2] = {-1, -1};
    CHECK(carm_eval(&m, 0, 0, 1000, &pose) == CARM_OK);
    CHECK(carm_project(&pose, X, uv) == CARM_ERR_BEHIND_SOURCE);
    X[2] = -800;
    CHECK(carm_project(&pose, X, uv) == CARM_ERR_BEHIND_SOURCE);
    CHECK(uv[0] == -1 && uv[1] == -1);
    X[2] = (carm_real)NAN;
    CHECK(carm_project(&pose, X, uv) == CARM_ERR_NONFINITE_INPUT);
    uv[0] = (carm_real)INFINITY;
    CHECK(carm_backproject(&pose, uv, X, X) == CARM_ERR_NONFINITE_INPUT);
    pose.K[0][0] = 0;
    uv[0] = 1;
    X[2] = 0;
    CHECK(carm_project(&pose, X, uv) == CARM_ERR_BAD_POSE);
    CHECK(carm_backproject(&pose, uv, X, X) == CARM_ERR_BAD_POSE);
  }
}

/* ---- intrinsics per kind ---------------------------------------------------------------- */

static double poly_by_definition(const double *c, int deg, double x, double y) {
  double s = 0;
  int n, mm;
  for (n = 0; n <= deg; ++n)
    for (mm = 0; mm <= n; ++mm) s += c[n * (n + 1) / 2 + mm] * pow(x, n - mm) * pow(y, mm);
  return s;
}

static void test_m2_m3(void) {
  carm_model m;
  carm_pose pose;
  size_t bad;
  int j, q;
  tb_default(&spec, CARM_KIND_M3);
  spec.deg_u = 4;
  spec.deg_v = 3;
  spec.alpha_c = 5;
  spec.alpha_s = 40;
  spec.beta_c = -3;
  spec.beta_s = 25;
  for (j = 0; j < 28; ++j) {
    spec.cu[j] = (j == 0 ? 512.0 : 0.0) + 3.0 * sin(1.0 + j);
    spec.cv[j] = (j == 0 ? 384.0 : 0.0) + 2.0 * cos(2.0 + j);
  }
  CHECK(build_and_load(&m, NULL, &bad) == CARM_OK);
  for (q = 0; q < 12; ++q) {
    const double alpha = -100 + 19.0 * q, beta = 50 - 9.0 * q, sid = 880 + 30.0 * q;
    const double x = (alpha - 5) / 40, y = (beta + 3) / 25;
    if (!CHECK(carm_eval(&m, (carm_real)alpha, (carm_real)beta, (carm_real)sid, &pose) == CARM_OK))
      continue;
    CHECK_REL(pose.K[0][0], 4.0 * (sid - 10.0));
    CHECK_REL(pose.K[1][1], 4.0 * (sid - 10.0));
    CHECK_REL(pose.K[0][2], poly_by_definition(spec.cu, 4, x, y));
    CHECK_REL(pose.K[1][2], poly_by_definition(spec.cv, 3, x, y));
    CHECK_EQ_INT(pose.flags, (alpha < -90 || alpha > 90 || beta < -45 || beta > 45 || sid < 900 ||
                              sid > 1200)
                                 ? CARM_FLAG_OUTSIDE_DOMAIN
                                 : 0);
  }
  /* every degree 0 .. 6 of the straight-line polynomial code, equal and unequal pairs */
  {
    static const uint32_t degs[][2] = {{0, 0}, {1, 0}, {2, 5}, {3, 3}, {5, 6}, {6, 6}, {6, 1}};
    size_t d;
    for (d = 0; d < sizeof degs / sizeof degs[0]; ++d) {
      carm_model md;
      spec.deg_u = degs[d][0];
      spec.deg_v = degs[d][1];
      if (!CHECK(build_and_load(&md, NULL, &bad) == CARM_OK)) continue;
      for (q = 0; q < 5; ++q) {
        const double alpha = -60 + 30.0 * q, beta = 30 - 15.0 * q;
        const double x = (alpha - 5) / 40, y = (beta + 3) / 25;
        if (!CHECK(carm_eval(&md, (carm_real)alpha, (carm_real)beta, 1000, &pose) == CARM_OK))
          continue;
        CHECK_REL(pose.K[0][2], poly_by_definition(spec.cu, (int)degs[d][0], x, y));
        CHECK_REL(pose.K[1][2], poly_by_definition(spec.cv, (int)degs[d][1], x, y));
      }
    }
    spec.deg_u = 4;
    spec.deg_v = 3;
  }

  /* each range on its own; the edges themselves are inside */
  CHECK(carm_eval(&m, 90, 45, 1200, &pose) == CARM_OK && pose.flags == 0);
  CHECK(carm_eval(&m, -90, -45, 900, &pose) == CARM_OK && pose.flags == 0);
  CHECK(carm_eval(&m, 90.5f, 0, 1000, &pose) == CARM_OK && pose.flags == CARM_FLAG_OUTSIDE_DOMAIN);
  CHECK(carm_eval(&m, 0, -45.5f, 1000, &pose) == CARM_OK && pose.flags == CARM_FLAG_OUTSIDE_DOMAIN);
  CHECK(carm_eval(&m, 0, 0, 899, &pose) == CARM_OK && pose.flags == CARM_FLAG_OUTSIDE_DOMAIN);
  CHECK(carm_eval(&m, 0, 0, 1201, &pose) == CARM_OK && pose.flags == CARM_FLAG_OUTSIDE_DOMAIN);

  /* M2: FIXED focal answers only at its SID (1000 +- 0.5) */
  tb_default(&spec, CARM_KIND_M2);
  spec.deg_u = 1;
  spec.cu[1] = 10;
  CHECK(build_and_load(&m, NULL, &bad) == CARM_OK);
  CHECK(carm_eval(&m, 30, 0, 1000.5f, &pose) == CARM_OK);
  CHECK_REL(pose.K[0][2], 511.5 + 10.0 * (30.0 / 30.0));
  CHECK_EQ_INT(pose.K[0][0], 4000);
  CHECK(carm_eval(&m, 30, 0, 1000.75f, &pose) == CARM_ERR_SID_NOT_CALIBRATED);
  CHECK(carm_eval(&m, 30, 0, 1100, &pose) == CARM_ERR_SID_NOT_CALIBRATED);
}

static void test_m1(void) {
  carm_model m;
  carm_pose pose, pose_m2;
  carm_model m2;
  size_t bad;
  tb_default(&spec, CARM_KIND_M1); /* views (-30, 0), (0, 10), (30, 20); pp (500 + i, 380 - i) */
  CHECK(build_and_load(&m, NULL, &bad) == CARM_OK);
  CHECK(carm_eval(&m, 0, 10, 1000, &pose) == CARM_OK);
  CHECK(pose.K[0][2] == 501 && pose.K[1][2] == 379 && pose.flags == 0);
  CHECK(carm_eval(&m, 0.3f, 10.3f, 1000, &pose) == CARM_OK); /* 0.42 deg away: still that view */
  CHECK(pose.K[0][2] == 501 && pose.flags == 0);
  /* far from any view: the nearest view's pp, flagged, and the model's extrinsics */
  CHECK(carm_eval(&m, 25, 25, 1000, &pose) == CARM_OK);
  CHECK(pose.K[0][2] == 502 && pose.K[1][2] == 378 && pose.flags == CARM_FLAG_NOT_CALIBRATED_VIEW);
  tb_default(&spec, CARM_KIND_DUMAY);
  CHECK(build_and_load(&m2, NULL, &bad) == CARM_OK);
  CHECK(carm_eval(&m2, 25, 25, 1000, &pose_m2) == CARM_OK);
  CHECK(memcmp(pose.R, pose_m2.R, sizeof pose.R) == 0);
  CHECK(memcmp(pose.source_w, pose_m2.source_w, sizeof pose.source_w) == 0);
  /* a tie between views 1 and 2 goes to the lower index */
  CHECK(carm_eval(&m, 15, 15, 1000, &pose) == CARM_OK);
  CHECK(pose.K[0][2] == 501 && pose.flags == CARM_FLAG_NOT_CALIBRATED_VIEW);
  /* outside the domain and far from a view: both flags */
  CHECK(carm_eval(&m, 120, 0, 1000, &pose) == CARM_OK);
  CHECK(pose.flags == (CARM_FLAG_OUTSIDE_DOMAIN | CARM_FLAG_NOT_CALIBRATED_VIEW));
  /* another SID */
  CHECK(carm_eval(&m, 0, 10, 1200, &pose) == CARM_ERR_SID_NOT_CALIBRATED);
}

static void test_per_view(void) {
  carm_model m;
  carm_pose pose;
  size_t bad;
  int i;
  tb_default(&spec, CARM_KIND_PER_VIEW);
  spec.views[2][2] = 1100; /* view 2 at another SID */
  spec.rows[1][3] = 0;     /* view 1: R = 90 deg about z */
  spec.rows[1][4] = -1;
  spec.rows[1][6] = 1;
  spec.rows[1][7] = 0;
  CHECK(build_and_load(&m, NULL, &bad) == CARM_OK);
  CHECK(carm_eval(&m, 30, 20, 1000, &pose) == CARM_OK); /* view 2 is at 1100: view 1 wins */
  CHECK(pose.flags == CARM_FLAG_NOT_CALIBRATED_VIEW);
  CHECK(pose.K[0][0] == 4010 && pose.K[0][2] == 511 && pose.K[1][2] == 386);
  CHECK(pose.R[0][1] == -1 && pose.R[1][0] == 1 && pose.R[2][2] == 1);
  CHECK(pose.t[0] == 1 && pose.t[1] == -2 && pose.t[2] == 801);
  /* source = -R^T t */
  CHECK_REL(pose.source_w[0], -(pose.R[1][0] * pose.t[1]));
  CHECK_REL(pose.source_w[1], -(pose.R[0][1] * pose.t[0]));
  CHECK_REL(pose.source_w[2], -801);
  for (i = 0; i < 3; ++i) CHECK_REL(pose.P[2][i], pose.R[2][i]);
  CHECK(carm_eval(&m, 30, 20, 1100.2f, &pose) == CARM_OK);
  CHECK(pose.K[0][0] == 4020 && pose.flags == 0);
  CHECK(carm_eval(&m, 30, 20, 1050, &pose) == CARM_ERR_SID_NOT_CALIBRATED);
}

/* ---- the API's edges -------------------------------------------------------------------- */

static void test_edges(void) {
  carm_model m, zeroed;
  carm_pose pose, untouched;
  carm_info info;
  size_t bad = 7, n;
  const carm_real nan = (carm_real)NAN, inf = (carm_real)INFINITY;
  tb_default(&spec, CARM_KIND_M3);
  spec.with_meta = 1;
  n = tb_write(&spec, buf, sizeof buf, NULL);
  CHECK(carm_load(&m, buf, n, &bad) == CARM_OK && bad == 0);
  CHECK(carm_load(&m, buf, n, NULL) == CARM_OK);
  memset(&pose, 0x5A, sizeof pose);
  untouched = pose;
  CHECK(carm_eval(&m, nan, 0, 1000, &pose) == CARM_ERR_NONFINITE_INPUT);
  CHECK(carm_eval(&m, 0, inf, 1000, &pose) == CARM_ERR_NONFINITE_INPUT);
  CHECK(carm_eval(&m, 0, 0, -inf, &pose) == CARM_ERR_NONFINITE_INPUT);
  CHECK(memcmp(&pose, &untouched, sizeof pose) == 0);
  CHECK(carm_eval(NULL, 0, 0, 1000, &pose) == CARM_ERR_NULL_ARGUMENT);
  CHECK(carm_eval(&m, 0, 0, 1000, NULL) == CARM_ERR_NULL_ARGUMENT);
  CHECK(carm_load(NULL, buf, n, &bad) == CARM_ERR_NULL_ARGUMENT);
  CHECK(carm_load(&m, NULL, n, &bad) == CARM_ERR_NULL_ARGUMENT);
  CHECK(carm_eval(&m, 0, 0, 1000, &pose) == CARM_ERR_NOT_LOADED); /* the failed load unloaded it */
  CHECK(carm_load(&m, NULL, 0, &bad) == CARM_ERR_TRUNCATED);
  memset(&zeroed, 0, sizeof zeroed);
  CHECK(carm_eval(&zeroed, 0, 0, 1000, &pose) == CARM_ERR_NOT_LOADED);
  CHECK(carm_get_info(&zeroed, &info) == CARM_ERR_NOT_LOADED);
  memset(&zeroed, 0xFF, sizeof zeroed);
  CHECK(carm_eval(&zeroed, 0, 0, 1000, &pose) == CARM_ERR_NOT_LOADED);
  CHECK(carm_project(NULL, NULL, NULL) == CARM_ERR_NULL_ARGUMENT);
  CHECK(carm_backproject(&pose, NULL, NULL, NULL) == CARM_ERR_NULL_ARGUMENT);

  /* a failed load over a good model leaves it unloaded */
  CHECK(carm_load(&m, buf, n, &bad) == CARM_OK);
  buf[40] ^= 1;
  CHECK(carm_load(&m, buf, n, &bad) == CARM_ERR_CRC && bad == n - 4);
  CHECK(carm_eval(&m, 0, 0, 1000, &pose) == CARM_ERR_NOT_LOADED);

  /* metadata, and a string longer than the copy keeps */
  spec.device = "a very long device name that does not fit into thirty-one bytes";
  n = tb_write(&spec, buf, sizeof buf, NULL);
  CHECK(carm_load(&m, buf, n, &bad) == CARM_OK);
  CHECK(carm_get_info(&m, &info) == CARM_OK);
  CHECK(info.kind == CARM_KIND_M3 && info.has_meta == 1 && info.image_width == 1024);
  CHECK(info.n_points == 1234 && info.n_rejected == 5 && info.seed == 42);
  CHECK(info.rms_px == 0.25 && info.created_unix_s == 1765000000);
  CHECK(strcmp(info.phantom, "board-27") == 0 && strcmp(info.fitter_version, "tb 1") == 0);
  CHECK(strlen(info.device) == CARM_META_STRING_CAPACITY - 1 && info.truncated == 1u);
  CHECK(strncmp(info.device, spec.device, CARM_META_STRING_CAPACITY - 1) == 0);
  CHECK(info.dataset_sha256[0] == 0xAB && info.dataset_sha256[31] == 0xAB);
}

/* ---- validation: each rule of section 4, with the offset reported ----------------------- */

#define EXPECT(status, offset, size) expect_load_error((status), (offset), (size), __LINE__)

static size_t fresh(uint32_t kind, tb_layout *lay) {
  tb_default(&spec, kind);
  return tb_write(&spec, buf, sizeof buf, lay);
}

static void patch_u32(size_t at, uint32_t v, size_t n) {
  tb_put_u32(buf + at, v);
  tb_recrc(buf, n);
}

static void patch_f64(size_t at, double v, size_t n) {
  tb_put_f64(buf + at, v);
  tb_recrc(buf, n);
}

static void test_validation(void) {
  carm_model m;
  carm_info info;
  tb_layout lay;
  size_t n, bad, mo, dm, ki, in, pp, vw;
  int i;

  /* header */
  n = fresh(CARM_KIND_M2, &lay);
  EXPECT(CARM_ERR_TRUNCATED, 31, 31);
  buf[3] ^= 0x20;
  EXPECT(CARM_ERR_BAD_MAGIC, 3, n);
  n = fresh(CARM_KIND_M2, &lay);
  buf[8] = 2;
  tb_recrc(buf, n);
  EXPECT(CARM_ERR_UNSUPPORTED_VERSION, 8, n);
  n = fresh(CARM_KIND_M2, &lay);
  EXPECT(CARM_ERR_FILE_SIZE, 12, n - 1);
  buf[n] = 0;
  EXPECT(CARM_ERR_FILE_SIZE, 12, n + 1);
  buf[n - 2] ^= 0x80;
  EXPECT(CARM_ERR_CRC, n - 4, n);
  n = fresh(CARM_KIND_M2, &lay);
  patch_u32(20, 1, n);
  EXPECT(CARM_ERR_RESERVED, 20, n);

  /* framing */
  n = fresh(CARM_KIND_M2, &lay);
  patch_u32(16, 0, n);
  EXPECT(CARM_ERR_FRAMING, 16, n);
  patch_u32(16, 65, n);
  EXPECT(CARM_ERR_FRAMING, 16, n);
  patch_u32(16, 6, n); /* one more than there are */
  EXPECT(CARM_ERR_FRAMING, n - 4, n);
  patch_u32(16, 4, n); /* one fewer: bytes remain */
  EXPECT(CARM_ERR_FRAMING, lay.section[TB_PPOL], n);
  n = fresh(CARM_KIND_M2, &lay);
  patch_u32(lay.section[TB_INTR] + 8, 1000, n);
  EXPECT(CARM_ERR_FRAMING, lay.section[TB_INTR] + 8, n);

  /* section flags and reserved fields */
  n = fresh(CARM_KIND_M2, &lay);
  ki = lay.section[TB_KINE];
  patch_u32(ki + 4, 3, n);
  EXPECT(CARM_ERR_RESERVED, ki + 4, n);
  patch_u32(ki + 4, 0, n);
  EXPECT(CARM_ERR_CRITICAL_FLAG, ki + 4, n);
  patch_u32(ki + 4, 1, n);
  patch_u32(ki + 12, 1u << 31, n);
  EXPECT(CARM_ERR_RESERVED, ki + 12, n);
  n = fresh(CARM_KIND_M2, &lay);
  mo = lay.section[TB_MODL] + 16;
  patch_u32(mo + 4, 8, n); /* bit 3: reserved (bits 1, 2 are the read-out, blob 1.2) */
  EXPECT(CARM_ERR_RESERVED, mo + 4, n);
  patch_u32(mo + 4, 6, n); /* mirrored in u and in v: a half turn, written as proper */
  EXPECT(CARM_ERR_BAD_VALUE, mo + 4, n);
  n = fresh(CARM_KIND_M2, &lay);
  in = lay.section[TB_INTR] + 16;
  patch_u32(in + 4, 1, n);
  EXPECT(CARM_ERR_RESERVED, in + 4, n);
  n = fresh(CARM_KIND_M2, &lay);
  dm = lay.section[TB_DOMN] + 16;
  patch_u32(dm + 68, 1, n);
  EXPECT(CARM_ERR_RESERVED, dm + 68, n);
  tb_default(&spec, CARM_KIND_M2);
  spec.with_meta = 1;
  n = tb_write(&spec, buf, sizeof buf, &lay);
  CHECK(carm_load(&m, buf, n, &bad) == CARM_OK);
  patch_u32(lay.section[TB_META] + 16 + 76, 1, n);
  EXPECT(CARM_ERR_RESERVED, lay.section[TB_META] + 16 + 76, n);
  patch_u32(lay.section[TB_META] + 16 + 76, 0, n);
  patch_u32(lay.section[TB_META] + 4, 1, n);
  EXPECT(CARM_ERR_CRITICAL_FLAG, lay.section[TB_META] + 4, n);

  /* newer minor with an unknown non-critical section: accepted, skipped */
  tb_default(&spec, CARM_KIND_M2);
  spec.version_minor = 3;
  spec.extra_tag = tb_tag("UNCT");
  spec.extra_size = 40;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_OK);
  CHECK(carm_get_info(&m, &info) == CARM_OK && info.version_minor == 3);
  /* unknown critical section: rejected */
  spec.extra_tag = tb_tag("DIST");
  spec.extra_flags = 1;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_UNKNOWN_CRITICAL);
  CHECK(bad == lay.section[TB_EXTRA]);
  /* a tag that is not printable ASCII */
  spec.extra_tag = tb_tag("UN\001T");
  spec.extra_flags = 0;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_FRAMING && bad == lay.section[TB_EXTRA] + 2);
  spec.extra_flags = 1;
  /* a known tag twice */
  spec.extra_tag = tb_tag("INTR");
  spec.extra_size = 24;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_DUPLICATE_SECTION && bad == lay.section[TB_EXTRA]);
  /* MODL not first */
  tb_default(&spec, CARM_KIND_M2);
  spec.omit = 1u << TB_MODL;
  spec.extra_tag = tb_tag("MODL");
  spec.extra_flags = 1;
  spec.extra_size = 24;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_MISSING_SECTION && bad == 24);
  /* META too short for its fixed part */
  tb_default(&spec, CARM_KIND_M2);
  spec.extra_tag = tb_tag("META");
  spec.extra_size = 10;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_SECTION_SIZE && bad == lay.section[TB_EXTRA] + 8);

  /* required / forbidden sections per kind */
  tb_default(&spec, CARM_KIND_M2);
  spec.omit = 1u << TB_INTR;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_MISSING_SECTION && bad == 16);
  tb_default(&spec, CARM_KIND_M3);
  spec.omit = 1u << TB_PPOL;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_MISSING_SECTION);
  tb_default(&spec, CARM_KIND_M1);
  spec.omit = 1u << TB_VIEW;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_MISSING_SECTION);
  tb_default(&spec, CARM_KIND_M1);
  spec.force = 1u << TB_PPOL;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_FORBIDDEN_SECTION && bad == lay.section[TB_PPOL]);
  tb_default(&spec, CARM_KIND_PER_VIEW);
  spec.force = 1u << TB_KINE;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_FORBIDDEN_SECTION && bad == lay.section[TB_KINE]);
  tb_default(&spec, CARM_KIND_M2);
  spec.force = 1u << TB_VIEW;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_FORBIDDEN_SECTION && bad == lay.section[TB_VIEW]);

  /* sizes vs counts */
  n = fresh(CARM_KIND_M2, &lay);
  pp = lay.section[TB_PPOL] + 16;
  patch_u32(pp, 1, n); /* deg_u 1 needs 16 more bytes than there are */
  EXPECT(CARM_ERR_SECTION_SIZE, lay.section[TB_PPOL] + 8, n);
  n = fresh(CARM_KIND_M1, &lay);
  vw = lay.section[TB_VIEW] + 16;
  patch_u32(vw, 2, n);
  EXPECT(CARM_ERR_BAD_VALUE, vw, n);
  patch_u32(vw, 3, n);
  patch_u32(vw + 4, 15, n);
  EXPECT(CARM_ERR_BAD_VALUE, vw + 4, n);

  /* counts and limits */
  tb_default(&spec, CARM_KIND_M1);
  for (i = 0; i < TB_MAX_VIEWS; ++i) spec.views[i][2] = 1000;
  spec.n_views = CARM_MAX_M1_VIEWS;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_OK);
  spec.n_views = CARM_MAX_M1_VIEWS + 1;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_LIMIT && bad == lay.section[TB_DOMN] + 16 + 64);
  tb_default(&spec, CARM_KIND_PER_VIEW);
  for (i = 0; i < TB_MAX_VIEWS; ++i) {
    int k;
    spec.views[i][2] = 1000;
    spec.rows[i][0] = 4000;
    for (k = 0; k < 9; ++k) spec.rows[i][3 + k] = (k % 4 == 0) ? 1.0 : 0.0;
  }
  spec.n_views = CARM_MAX_PER_VIEW_VIEWS;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_OK);
  spec.n_views = CARM_MAX_PER_VIEW_VIEWS + 1;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_LIMIT);
  tb_default(&spec, CARM_KIND_M3);
  spec.n_views = TB_MAX_VIEWS; /* M3 keeps no table: any count up to the format's limit */
  for (i = 0; i < TB_MAX_VIEWS; ++i) spec.views[i][2] = 1000;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_OK);
  n = fresh(CARM_KIND_M2, &lay);
  dm = lay.section[TB_DOMN] + 16;
  patch_u32(dm + 64, 0, n);
  EXPECT(CARM_ERR_BAD_VALUE, dm + 64, n);
  patch_u32(dm + 64, 1025, n);
  EXPECT(CARM_ERR_BAD_VALUE, dm + 64, n);
  n = fresh(CARM_KIND_M2, &lay);
  patch_u32(lay.section[TB_PPOL] + 16, 7, n);
  EXPECT(CARM_ERR_BAD_VALUE, lay.section[TB_PPOL] + 16, n);
  tb_default(&spec, CARM_KIND_DUMAY);
  spec.deg_v = 1;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_BAD_VALUE && bad == lay.section[TB_PPOL] + 20);

  /* values */
  n = fresh(CARM_KIND_M2, &lay);
  mo = lay.section[TB_MODL] + 16;
  patch_u32(mo, 7, n);
  EXPECT(CARM_ERR_BAD_VALUE, mo, n);
  patch_u32(mo, 6, n); /* FLEX (1.1) is a kind, but it needs its FLEX section */
  EXPECT(CARM_ERR_MISSING_SECTION, 16, n);
  patch_u32(mo, 0, n);
  EXPECT(CARM_ERR_BAD_VALUE, mo, n);
  patch_u32(mo, 2, n);
  patch_u32(mo + 8, 0, n);
  EXPECT(CARM_ERR_BAD_VALUE, mo + 8, n);
  patch_u32(mo + 8, 65536, n);
  EXPECT(CARM_ERR_BAD_VALUE, mo + 8, n);
  patch_u32(mo + 8, 1024, n);
  patch_f64(mo + 16, -0.3, n);
  EXPECT(CARM_ERR_BAD_VALUE, mo + 16, n);
  patch_f64(mo + 16, NAN, n);
  EXPECT(CARM_ERR_BAD_VALUE, mo + 16, n);
  patch_f64(mo + 16, 0.3, n);
  dm = lay.section[TB_DOMN] + 16;
  patch_f64(dm + 8, -91, n); /* alpha_max < alpha_min */
  EXPECT(CARM_ERR_BAD_VALUE, dm + 8, n);
  patch_f64(dm + 8, 90, n);
  patch_f64(dm + 48, -0.1, n);
  EXPECT(CARM_ERR_BAD_VALUE, dm + 48, n);
  patch_f64(dm + 48, 0.5, n);
  patch_f64(dm + 72 + 24 + 16, 0, n); /* view 1's sid */
  EXPECT(CARM_ERR_BAD_VALUE, dm + 72 + 24 + 16, n);
  n = fresh(CARM_KIND_M2, &lay);
  ki = lay.section[TB_KINE] + 16;
  patch_f64(ki + 80, INFINITY, n);
  EXPECT(CARM_ERR_BAD_VALUE, ki + 80, n);
  n = fresh(CARM_KIND_M2, &lay);
  patch_f64(ki + 96, 0, n);
  EXPECT(CARM_ERR_BAD_VALUE, ki + 96, n);
  n = fresh(CARM_KIND_M2, &lay);
  in = lay.section[TB_INTR] + 16;
  patch_u32(in, 2, n); /* M2 must use FIXED */
  EXPECT(CARM_ERR_BAD_VALUE, in, n);
  patch_u32(in, 1, n);
  patch_f64(in + 16, 0, n);
  EXPECT(CARM_ERR_BAD_VALUE, in + 16, n);
  tb_default(&spec, CARM_KIND_M3);
  spec.focal2 = -900; /* sid_min + delta = 0 */
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_BAD_VALUE && bad == lay.section[TB_INTR] + 32);
  spec.focal2 = -899;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_OK);
  tb_default(&spec, CARM_KIND_M3);
  spec.focal_kind = 1;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_BAD_VALUE && bad == lay.section[TB_INTR] + 16);
  tb_default(&spec, CARM_KIND_PER_VIEW);
  spec.rows[2][0] = 0;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_BAD_VALUE &&
        bad == lay.section[TB_VIEW] + 16 + 8 + 2 * 15 * 8);
  tb_default(&spec, CARM_KIND_M2);
  spec.with_meta = 1;
  spec.phantom =
      "0123456789012345678901234567890123456789012345678901234567890123456789012345678901234567890"
      "1234567890123456789012345678901234567890123456789012345678901234567890123456789012345678901"
      "234567890123456789012345678901234567890123456789012345678901234567890123456789";
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_BAD_VALUE);
  CHECK(bad == lay.section[TB_META] + 16 + 80 + 2 + strlen(spec.device));

  /* rotations and the axis */
  tb_default(&spec, CARM_KIND_M2);
  spec.E0[0] = 1 + 2e-9;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_NOT_ROTATION && bad == lay.section[TB_KINE] + 16);
  spec.E0[0] = 1 + 2e-10; /* within tolerance */
  CHECK(build_and_load(&m, &lay, &bad) == CARM_OK);
  tb_default(&spec, CARM_KIND_M2);
  spec.Eac[8] = -1; /* a mirror: orthogonal, det -1 */
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_NOT_ROTATION &&
        bad == lay.section[TB_KINE] + 16 + 152);
  tb_default(&spec, CARM_KIND_M2);
  spec.a[1] = 1 + 2e-9;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_NOT_ROTATION &&
        bad == lay.section[TB_KINE] + 16 + 104);
  spec.a[1] = 1 - 5e-10;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_OK);
  tb_default(&spec, CARM_KIND_PER_VIEW);
  spec.rows[1][5] = 0.1;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_NOT_ROTATION &&
        bad == lay.section[TB_VIEW] + 16 + 8 + 15 * 8 + 24);
}

/* ---- corruption sweeps over one blob per kind ------------------------------------------- */

static void test_sweeps(void) {
  static uint8_t blob[TB_CAPACITY], work[TB_CAPACITY];
  sweep_result r;
  static const uint32_t kinds[5] = {CARM_KIND_M1, CARM_KIND_M2, CARM_KIND_M3, CARM_KIND_DUMAY,
                                    CARM_KIND_PER_VIEW};
  static const char *names[5] = {"m1", "m2", "m3", "dumay", "per-view"};
  int k;
  for (k = 0; k < 5; ++k) {
    size_t n;
    tb_default(&spec, kinds[k]);
    spec.with_meta = 1;
    if (kinds[k] == CARM_KIND_M3) spec.deg_u = spec.deg_v = 4;
    n = tb_write(&spec, blob, sizeof blob, NULL);
    r = corrupt_sweep(blob, n, work);
    if (!CHECK(r.base_rejected == 0 && r.truncated_accepted == 0 && r.flips_accepted == 0 &&
               r.recrc_bad == 0))
      printf("     %s: base %ld, truncations accepted %ld, flips accepted %ld, re-CRC bad %ld\n",
             names[k], r.base_rejected, r.truncated_accepted, r.flips_accepted, r.recrc_bad);
  }
}

/* CARM_ERR_NONFINITE_RESULT: an overflowing model is refused with a zeroed pose; a model
 * whose outputs are all finite but large enough that their sum overflows (carm_eval's fast
 * check) is still answered, by the exact check. */
static void test_nonfinite_result(void) {
  /* largest magnitudes carm_real holds with room for a few terms, but not for their sum */
  const double huge = sizeof(carm_real) == 4 ? 2e38 : 1.5e308;
  carm_model m;
  carm_pose pose;
  size_t bad;
  int i, j, all_zero = 1, all_finite = 1;

  tb_default(&spec, CARM_KIND_M3);
  spec.focal1 = sizeof(carm_real) == 4 ? 1e36 : 1e306; /* k: f = k (sid + delta) overflows */
  CHECK(build_and_load(&m, NULL, &bad) == CARM_OK);
  memset(&pose, 0x7F, sizeof pose);
  CHECK(carm_eval(&m, 0, 0, 1000, &pose) == CARM_ERR_NONFINITE_RESULT);
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 4; ++j) all_zero &= pose.P[i][j] == 0;
  CHECK(all_zero && pose.K[0][0] == 0 && pose.flags == 0 && pose.detector_centre_w[2] == 0);

  tb_default(&spec, CARM_KIND_M2);
  spec.focal1 = huge; /* f: P[0][0] = P[1][1] = f, finite, their sum is not */
  CHECK(build_and_load(&m, NULL, &bad) == CARM_OK);
  if (CHECK(carm_eval(&m, 0, 0, 1000, &pose) == CARM_OK)) {
    for (i = 0; i < 3; ++i)
      for (j = 0; j < 4; ++j) all_finite &= isfinite(pose.P[i][j]) != 0;
    CHECK(all_finite);
    CHECK_REL(pose.P[0][0], huge);
    CHECK_REL(pose.P[1][1], huge);
    CHECK_REL(pose.detector_centre_w[2], huge * 0.3 - 800.0);
  }
}

/* carm_project / carm_backproject never answer CARM_OK with a non-finite number: a pose with a
 * NaN in R or t is a bad pose; a point or pixel whose arithmetic overflows is a non-finite
 * result; a far but finite pixel still gives a unit direction. */
static void test_project_nonfinite(void) {
  const carm_real big = sizeof(carm_real) == 4 ? (carm_real)3e38 : (carm_real)1e308;
  const carm_real X0[3] = {10, 20, 30};
  carm_model m;
  carm_pose pose, bad_pose;
  carm_real X[3], uv[2] = {7, 7}, o[3], d[3];
  size_t bad;
  tb_default(&spec, CARM_KIND_M3);
  CHECK(build_and_load(&m, NULL, &bad) == CARM_OK);
  CHECK(carm_eval(&m, 10, 5, 1000, &pose) == CARM_OK);
  CHECK(carm_project(&pose, X0, uv) == CARM_OK && isfinite(uv[0]) && isfinite(uv[1]));

  bad_pose = pose;
  bad_pose.R[0][0] = (carm_real)NAN; /* a NaN rotation */
  uv[0] = uv[1] = 7;
  CHECK_EQ_INT(carm_project(&bad_pose, X0, uv), CARM_ERR_BAD_POSE);
  CHECK(uv[0] == 7 && uv[1] == 7);
  CHECK_EQ_INT(carm_backproject(&bad_pose, uv, o, d), CARM_ERR_BAD_POSE);
  bad_pose = pose;
  bad_pose.t[1] = (carm_real)INFINITY;
  CHECK_EQ_INT(carm_project(&bad_pose, X0, uv), CARM_ERR_BAD_POSE);
  bad_pose = pose;
  bad_pose.source_w[2] = (carm_real)NAN;
  CHECK_EQ_INT(carm_backproject(&bad_pose, uv, o, d), CARM_ERR_BAD_POSE);

  /* a point at 1e308 mm: each |X_cam| component is at most sqrt(3) 1e308, still finite, so
   * the answer is a finite pixel or CARM_ERR_NONFINITE_RESULT, never a non-finite CARM_OK */
  X[0] = X[1] = X[2] = big;
  uv[0] = uv[1] = 7;
  if (carm_project(&pose, X, uv) == CARM_OK)
    CHECK(isfinite(uv[0]) && isfinite(uv[1]));
  else
    CHECK(uv[0] == 7 && uv[1] == 7);
  /* the rest in the camera frame: R = I, t = 0 */
  bad_pose = pose;
  memset(bad_pose.R, 0, sizeof bad_pose.R);
  memset(bad_pose.t, 0, sizeof bad_pose.t);
  bad_pose.R[0][0] = bad_pose.R[1][1] = bad_pose.R[2][2] = 1;
  /* R X + t overflows: x = big + big */
  bad_pose.t[0] = big;
  X[0] = big;
  X[1] = 0;
  X[2] = 1;
  uv[0] = uv[1] = 7;
  CHECK_EQ_INT(carm_project(&bad_pose, X, uv), CARM_ERR_NONFINITE_RESULT);
  CHECK(uv[0] == 7 && uv[1] == 7);
  bad_pose.t[0] = 0;
  /* a finite X_cam whose components' sum overflows still gives its finite pixel
   * (x / z = y / z = 1e8) */
  X[0] = X[1] = big;
  X[2] = big * (carm_real)1e-8;
  if (CHECK(carm_project(&bad_pose, X, uv) == CARM_OK)) {
    CHECK(isfinite(uv[0]) && isfinite(uv[1]));
    CHECK_NEAR(uv[0], pose.K[0][0] * 1e8 + pose.K[0][2], 1e-5 * pose.K[0][0] * 1e8);
  }
  /* a point a hair in front of the source plane, far off the axis: x / z overflows */
  X[0] = sizeof(carm_real) == 4 ? (carm_real)1e30 : (carm_real)1e200;
  X[1] = 0;
  X[2] = sizeof(carm_real) == 4 ? (carm_real)1e-30 : (carm_real)1e-200;
  CHECK_EQ_INT(carm_project(&bad_pose, X, uv), CARM_ERR_NONFINITE_RESULT);

  /* a pixel near 1e308: the direction is still a finite unit vector */
  uv[0] = big;
  uv[1] = -big;
  if (CHECK(carm_backproject(&pose, uv, o, d) == CARM_OK)) {
    CHECK(isfinite(d[0]) && isfinite(d[1]) && isfinite(d[2]));
    CHECK_NEAR(sqrt((double)d[0] * d[0] + (double)d[1] * d[1] + (double)d[2] * d[2]), 1.0, 1e-6);
  }
  /* ... unless (uv - pp) / f itself overflows */
  bad_pose = pose;
  bad_pose.K[0][0] = (carm_real)1e-30;
  CHECK_EQ_INT(carm_backproject(&bad_pose, uv, o, d), CARM_ERR_NONFINITE_RESULT);
}

/* docs/blob-format.md 3.5 and 3.7: DOMN angles within +-360 degrees; META strings UTF-8
 * (shortest forms, no surrogates, <= U+10FFFF, no NUL), refused at the string's first byte;
 * a copy cut to CARM_META_STRING_CAPACITY ends on a character boundary. */
static void test_angles_and_strings(void) {
  carm_model m;
  carm_info info;
  tb_layout lay;
  size_t bad, dm, dev;
  static const char *const invalid[] = {"\xC0\x80", "\xE0\x80\x80", "\xED\xA0\x80",
                                        "\xF4\x90\x80\x80", "\xF8\x88\x80\x80\x80",
                                        "ok\x80", "\xC3"};
  unsigned i;

  tb_default(&spec, CARM_KIND_M2);
  spec.dom[0] = -360;
  spec.dom[1] = 360;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_OK);
  dm = lay.section[TB_DOMN] + 16;
  spec.dom[1] = 2.7e155; /* the angle that made carm_blob_dump.py --eval overflow */
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_BAD_VALUE && bad == dm + 8);
  spec.dom[1] = 360;
  spec.dom[2] = -360.5;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_BAD_VALUE && bad == dm + 16);
  tb_default(&spec, CARM_KIND_M2);
  spec.views[1][0] = 361;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_BAD_VALUE && bad == dm + 72 + 24);

  tb_default(&spec, CARM_KIND_M3);
  spec.with_meta = 1;
  for (i = 0; i < sizeof invalid / sizeof invalid[0]; ++i) {
    spec.device = invalid[i];
    CHECK(build_and_load(&m, &lay, &bad) == CARM_ERR_BAD_VALUE);
    CHECK_EQ_INT((int)bad, (int)(lay.section[TB_META] + 16 + 80 + 2));
  }
  spec.device = "U+10FFFF \xF4\x8F\xBF\xBF, U+D7FF \xED\x9F\xBF, e \xC3\xA9";
  CHECK(build_and_load(&m, &lay, &bad) == CARM_OK);
  /* 30 ASCII bytes then a 2-byte character: the 31-byte copy stops before it */
  spec.device = "123456789012345678901234567890\xC3\xA9 and more";
  dev = 30;
  CHECK(build_and_load(&m, &lay, &bad) == CARM_OK && carm_get_info(&m, &info) == CARM_OK);
  CHECK(strlen(info.device) == (CARM_META_STRING_CAPACITY == 32 ? dev : strlen(info.device)));
  CHECK(info.truncated == 1u);
}

int main(void) {
  test_basics();
  test_angles_and_strings();
  test_version();
  test_project_nonfinite();
  test_ideal_geometry();
  test_m2_m3();
  test_m1();
  test_per_view();
  test_edges();
  test_nonfinite_result();
  test_validation();
  test_sweeps();
  CHECK_FINISH();
}
