/* Golden vectors (golden/golden_v1.c, golden_v1_1.c and golden_v1_2.c: blobs by the C++ writer, expected values by the Eigen
 * reference) against the runtime, plus corruption sweeps over each golden blob.
 *
 * Double build: every query's status and flags equal, and every output x within
 *   |x - y| <= TOL_GOLDEN_REL * max(1, |y|)          (K, R, t, source_w, detector_centre_w)
 *   |x - y| <= TOL_GOLDEN_REL * max(1, max_j |P_ij|)  (P, row i: the row's own scale, since
 *                                                     its entries mix px and px*mm)
 * Single-precision build: status equal; a lattice of world points spread through the
 * imaged volume (5 x 5 pixels x 3 depths, located with the reference pose) is projected with
 * the float pose and with the reference P in double; the largest pixel difference must stay
 * within TOL_F32_PX. The figure measured is printed (docs/runtime.md quotes it). */
#include "carm/carm.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "corrupt_sweep.h"
#include "golden/golden.h"

static carm_status expected_status(int golden_status) {
  switch (golden_status) {
    case 0: return CARM_OK;
    case 1: return CARM_ERR_NONFINITE_INPUT;
    case 2: return CARM_ERR_SID_NOT_CALIBRATED;
  }
  return (carm_status)-1;
}

static double rel_err(double x, double y, double scale) {
  const double s = fabs(y) > scale ? fabs(y) : scale;
  return fabs(x - y) / (s > 1.0 ? s : 1.0);
}

/* Largest scaled error between the runtime pose and the golden query. */
static double pose_error(const carm_pose *p, const golden_query *g) {
  double e = 0, v;
  int i, j;
#define UPD(x, y, scale)                   \
  do {                                     \
    v = rel_err((x), (y), (scale));        \
    if (!(v <= e)) e = v; /* NaN sticks */ \
  } while (0)
  for (i = 0; i < 3; ++i) {
    double row_scale = 0;
    for (j = 0; j < 4; ++j)
      if (fabs(g->P[4 * i + j]) > row_scale) row_scale = fabs(g->P[4 * i + j]);
    for (j = 0; j < 3; ++j) {
      UPD(p->K[i][j], g->K[3 * i + j], 0);
      UPD(p->R[i][j], g->R[3 * i + j], 0);
    }
    for (j = 0; j < 4; ++j) UPD(p->P[i][j], g->P[4 * i + j], row_scale);
    UPD(p->t[i], g->t[i], 0);
    UPD(p->source_w[i], g->source_w[i], 0);
    UPD(p->detector_centre_w[i], g->detector_centre_w[i], 0);
  }
#undef UPD
  return e;
}

#ifdef CARM_SINGLE_PRECISION
/* Largest pixel difference over the lattice between the float pose and the reference. */
static double lattice_px_error(const carm_pose *p, const golden_query *g, double width,
                               double height) {
  double worst = 0;
  int iu, iv, id;
  const double *R = g->R, *t = g->t, *K = g->K;
  for (iu = 0; iu < 5; ++iu)
    for (iv = 0; iv < 5; ++iv)
      for (id = 0; id < 3; ++id) {
        const double u = (width - 1) * iu / 4.0, v = (height - 1) * iv / 4.0;
        /* the camera-frame ray through (u, v), at 40 %, 55 %, 70 % of the distance from
         * the source to the detector centre (taken from the golden outputs) */
        const double dx = g->detector_centre_w[0] - g->source_w[0];
        const double dy = g->detector_centre_w[1] - g->source_w[1];
        const double dz = g->detector_centre_w[2] - g->source_w[2];
        const double depth = (0.40 + 0.15 * id) * sqrt(dx * dx + dy * dy + dz * dz);
        double d[3], X[3], h[3];
        carm_real Xf[3], uv[2];
        int i;
        d[1] = (v - K[5]) / K[4] * depth; /* K^-1 (u, v, 1): FLEX's K has a skew K[1] */
        d[0] = (u - K[2] - K[1] * d[1] / depth) / K[0] * depth;
        d[2] = depth;
        for (i = 0; i < 3; ++i) /* X = R^T (d - t) */
          X[i] = R[i] * (d[0] - t[0]) + R[3 + i] * (d[1] - t[1]) + R[6 + i] * (d[2] - t[2]);
        for (i = 0; i < 3; ++i)
          h[i] = g->P[4 * i] * X[0] + g->P[4 * i + 1] * X[1] + g->P[4 * i + 2] * X[2] + g->P[4 * i + 3];
        for (i = 0; i < 3; ++i) Xf[i] = (carm_real)X[i];
        if (carm_project(p, Xf, uv) != CARM_OK) return HUGE_VAL;
        {
          const double eu = fabs(uv[0] - h[0] / h[2]), ev = fabs(uv[1] - h[1] / h[2]);
          if (!(eu <= worst)) worst = eu;
          if (!(ev <= worst)) worst = ev;
        }
      }
  return worst;
}
#endif

#ifdef CARM_SINGLE_PRECISION
/* Within float rounding (1e-6 relative) of an edge of the domain: the golden set holds
 * queries one double ulp outside the edges, which a float cannot tell from the edge. */
static int near(double x, double edge) {
  return fabs(x - edge) <= 1e-6 * (fabs(edge) > 1 ? fabs(edge) : 1);
}
static int near_domain_edge(const golden_query *g, const carm_info *in) {
  return near(g->alpha_deg, in->alpha_min_deg) || near(g->alpha_deg, in->alpha_max_deg) ||
         near(g->beta_deg, in->beta_min_deg) || near(g->beta_deg, in->beta_max_deg) ||
         near(g->sid_mm, in->sid_min_mm) || near(g->sid_mm, in->sid_max_mm);
}
#endif

static void test_model(const golden_model *gm) {
  static uint8_t work[1 << 16];
  carm_model m;
  carm_info info;
  size_t bad = 99, q;
  long status_mismatch = 0, flag_mismatch = 0, value_fail = 0, n_ok = 0, edge_flags = 0;
  double worst = 0, worst_px = 0;
  const carm_status ls = carm_load(&m, gm->blob, gm->blob_size, &bad);
  if (!CHECK(ls == CARM_OK)) {
    printf("     %s: %s at byte %lu\n", gm->name, carm_status_name(ls), (unsigned long)bad);
    return;
  }
  CHECK(carm_get_info(&m, &info) == CARM_OK && (int)info.kind == gm->model_kind);
  CHECK(gm->n_queries > 0);
  for (q = 0; q < gm->n_queries; ++q) {
    const golden_query *g = &gm->queries[q];
    carm_pose p;
    const carm_status s = carm_eval(&m, (carm_real)g->alpha_deg, (carm_real)g->beta_deg,
                                    (carm_real)g->sid_mm, &p);
    if (s != expected_status(g->status)) {
      if (status_mismatch++ < 5)
        printf("     %s query %lu (%g, %g, %g): status %s, golden %d\n", gm->name,
               (unsigned long)q, g->alpha_deg, g->beta_deg, g->sid_mm, carm_status_name(s),
               g->status);
      continue;
    }
    if (s != CARM_OK) continue;
    ++n_ok;
#ifdef CARM_SINGLE_PRECISION
    if (p.flags != g->flags && (p.flags ^ g->flags) == CARM_FLAG_OUTSIDE_DOMAIN &&
        near_domain_edge(g, &info)) {
      ++edge_flags;
    } else
#endif
    if (p.flags != g->flags) {
      if (flag_mismatch++ < 5)
        printf("     %s query %lu (%g, %g, %g): flags %u, golden %u\n", gm->name,
               (unsigned long)q, g->alpha_deg, g->beta_deg, g->sid_mm, (unsigned)p.flags,
               g->flags);
    }
#ifdef CARM_SINGLE_PRECISION
    {
      const double e = lattice_px_error(&p, g, info.image_width, info.image_height);
      if (!(e <= worst_px)) worst_px = e;
      if (!(e <= TOL_F32_PX) && value_fail++ < 5)
        printf("     %s query %lu (%g, %g, %g): lattice error %.3g px\n", gm->name,
               (unsigned long)q, g->alpha_deg, g->beta_deg, g->sid_mm, e);
    }
#else
    {
      const double e = pose_error(&p, g);
      if (!(e <= worst)) worst = e;
      if (!(e <= TOL_GOLDEN_REL)) {
        if (value_fail++ < 5)
          printf("     %s query %lu (%g, %g, %g): scaled error %.3g\n", gm->name,
                 (unsigned long)q, g->alpha_deg, g->beta_deg, g->sid_mm, e);
      }
    }
#endif
  }
  CHECK(status_mismatch == 0);
  CHECK(value_fail == 0);
#ifdef CARM_SINGLE_PRECISION
  /* only OUTSIDE_DOMAIN, and only within float rounding of an edge, may differ */
  CHECK(flag_mismatch == 0);
  printf("# %s (float): %lu queries, %ld ok, largest lattice pixel error %.3g px, "
         "%ld edge queries whose flag float cannot resolve\n",
         gm->name, (unsigned long)gm->n_queries, n_ok, worst_px, edge_flags);
#else
  CHECK(flag_mismatch == 0);
  printf("# %s (double): %lu queries, %ld ok, largest scaled error %.3g\n", gm->name,
         (unsigned long)gm->n_queries, n_ok, worst);
#endif
  (void)pose_error;
  (void)edge_flags;
  (void)worst;
  (void)worst_px;

  if (CHECK(gm->blob_size <= sizeof work)) {
    const sweep_result r = corrupt_sweep(gm->blob, gm->blob_size, work);
    if (!CHECK(r.base_rejected == 0 && r.truncated_accepted == 0 && r.flips_accepted == 0 &&
               r.recrc_bad == 0))
      printf("     %s sweep: truncations accepted %ld, flips accepted %ld, re-CRC bad %ld\n",
             gm->name, r.truncated_accepted, r.flips_accepted, r.recrc_bad);
    printf("# %s sweep: %lu bytes, re-CRC flips accepted %ld of %lu\n", gm->name,
           (unsigned long)gm->blob_size, r.recrc_accepted, (unsigned long)(8 * (gm->blob_size - 4)));
  }
}

static const golden_model *find_golden(const golden_model *table, size_t n, const char *name) {
  size_t i;
  for (i = 0; i < n; ++i)
    if (strcmp(table[i].name, name) == 0) return &table[i];
  return NULL;
}

/* A mirrored model against the proper model it copies (truth the flip code did not make:
 * the proper blob's own pose): K, P of the mirrored one are F times the proper one's
 * (TOL_GOLDEN_REL of the row's scale), R, t, source and detector centre are bit for bit the
 * same, fx or fy is negative, carm_project lands on the flipped pixel, carm_backproject of
 * the flipped pixel gives the proper ray, and carm_info names the read-out. */
static void check_mirror_pair(const golden_model *mir, const golden_model *prop, int row,
                              unsigned readout) {
  static carm_model mm, mp;
  carm_info info;
  size_t q, n_ok = 0;
  double worst = 0;
  if (!CHECK(mir && prop)) return;
  if (!CHECK(carm_load(&mm, mir->blob, mir->blob_size, NULL) == CARM_OK)) return;
  if (!CHECK(carm_load(&mp, prop->blob, prop->blob_size, NULL) == CARM_OK)) return;
  CHECK(carm_get_info(&mm, &info) == CARM_OK && info.readout == readout &&
        info.version_minor == 2);
  {
    carm_info pi;
    CHECK(carm_get_info(&mp, &pi) == CARM_OK && pi.readout == CARM_READOUT_PROPER);
  }
  {
    const double n = row == 0 ? info.image_width - 1.0 : info.image_height - 1.0;
    for (q = 0; q < mir->n_queries; ++q) {
      const golden_query *g = &mir->queries[q];
      carm_pose a, b;
      carm_real X[3], uv_a[2], uv_b[2], o[3], d_a[3], d_b[3];
      int i, j;
      const carm_status sa = carm_eval(&mm, g->alpha_deg, g->beta_deg, g->sid_mm, &a);
      const carm_status sb = carm_eval(&mp, g->alpha_deg, g->beta_deg, g->sid_mm, &b);
      CHECK(sa == sb);
      if (sa != CARM_OK || sb != CARM_OK) continue;
      ++n_ok;
      CHECK(a.K[row][row] < 0 && b.K[row][row] > 0);
      for (i = 0; i < 3; ++i) {
        double scale = 1;
        for (j = 0; j < 4; ++j)
          if (fabs(b.P[i][j]) > scale) scale = fabs(b.P[i][j]);
        for (j = 0; j < 3; ++j) {
          const double kf = i == row ? n * b.K[2][j] - b.K[i][j] : b.K[i][j];
          const double e = fabs(a.K[i][j] - kf) / (fabs(kf) > 1 ? fabs(kf) : 1);
          if (!(e <= worst)) worst = e;
          CHECK(a.R[i][j] == b.R[i][j]);
        }
        for (j = 0; j < 4; ++j) {
          const double pf = i == row ? n * b.P[2][j] - b.P[i][j] : b.P[i][j];
          const double e = fabs(a.P[i][j] - pf) / scale;
          if (!(e <= worst)) worst = e;
        }
        CHECK(a.t[i] == b.t[i] && a.source_w[i] == b.source_w[i] &&
              a.detector_centre_w[i] == b.detector_centre_w[i]);
      }
      /* a point between the source and the detector, off the central ray */
      for (i = 0; i < 3; ++i)
        X[i] = (carm_real)(0.6 * b.source_w[i] + 0.4 * b.detector_centre_w[i] + 7.0 * (i + 1));
      if (CHECK(carm_project(&a, X, uv_a) == CARM_OK && carm_project(&b, X, uv_b) == CARM_OK)) {
        const double e = fabs(uv_a[row] - (n - uv_b[row])) + fabs(uv_a[1 - row] - uv_b[1 - row]);
        if (!(e / 1e3 <= worst)) worst = e / 1e3; /* px, against ~1e3 px */
      }
      if (CHECK(carm_backproject(&a, uv_a, o, d_a) == CARM_OK &&
                carm_backproject(&b, uv_b, o, d_b) == CARM_OK))
        for (i = 0; i < 3; ++i) {
          const double e = fabs(d_a[i] - d_b[i]);
          if (!(e <= worst)) worst = e;
        }
    }
  }
  CHECK(n_ok > 0);
#ifdef CARM_SINGLE_PRECISION
  CHECK(worst <= 1e-3);
#else
  CHECK(worst <= TOL_GOLDEN_REL);
#endif
  printf("# %s against %s: %lu poses, largest scaled difference from F * proper %.3g\n",
         mir->name, prop->name, (unsigned long)n_ok, worst);
}

/* The status carm_load gives `blob` with its MODL flags byte (offset 44) set to `flags` and
 * the CRC fixed; *bad the offset it reports. */
static carm_status load_with_flags(const golden_model *g, uint8_t flags, size_t *bad) {
  static uint8_t work[1 << 16];
  static carm_model m;
  const size_t n = g->blob_size;
  uint32_t crc;
  memcpy(work, g->blob, n);
  work[44] = flags;
  crc = carm_crc32(work, n - 4);
  work[n - 4] = (uint8_t)crc;
  work[n - 3] = (uint8_t)(crc >> 8);
  work[n - 2] = (uint8_t)(crc >> 16);
  work[n - 1] = (uint8_t)(crc >> 24);
  return carm_load(&m, work, n, bad);
}

/* Both read-out bits at once is a half turn, refused (BAD_VALUE at MODL.flags, offset 44);
 * so is any other bit above 2 (RESERVED). The blob is the u-mirrored one with the CRC fixed. */
static void check_mirror_flags_refused(const golden_model *mir) {
  size_t bad = 0;
  if (!CHECK(mir && mir->blob_size <= 1 << 16)) return;
  CHECK(mir->blob[44] == 2); /* MODL.flags = mirrored in u */
  CHECK(load_with_flags(mir, 2, &bad) == CARM_OK && bad == 0);
  CHECK(load_with_flags(mir, 6, &bad) == CARM_ERR_BAD_VALUE && bad == 44);
  CHECK(load_with_flags(mir, 7, &bad) == CARM_ERR_BAD_VALUE && bad == 44);
  CHECK(load_with_flags(mir, 10, &bad) == CARM_ERR_RESERVED && bad == 44); /* bits 1 and 3 */
}

static void test_mirrored_readout(void) {
  const golden_model *mu = find_golden(golden_models_v1_2, golden_model_count_v1_2, "m3_mirrored_u");
  const golden_model *mv =
      find_golden(golden_models_v1_2, golden_model_count_v1_2, "flex_poly_mirrored_v");
  check_mirror_pair(mu, find_golden(golden_models, golden_model_count, "m3_deg4"), 0,
                    CARM_READOUT_MIRRORED_U);
  check_mirror_pair(mv, find_golden(golden_models_v1_1, golden_model_count_v1_1, "flex_poly"), 1,
                    CARM_READOUT_MIRRORED_V);
  check_mirror_flags_refused(mu);
}

int main(void) {
  size_t i;
  int kinds_seen = 0;
  CHECK(golden_model_count > 0);
  for (i = 0; i < golden_model_count; ++i) {
    kinds_seen |= 1 << golden_models[i].model_kind;
    test_model(&golden_models[i]);
  }
  CHECK(kinds_seen == 0x3E); /* every kind 1..5 has a 1.0 golden blob */
  CHECK(golden_model_count_v1_1 > 0);
  for (i = 0; i < golden_model_count_v1_1; ++i) {
    CHECK(golden_models_v1_1[i].model_kind == CARM_KIND_FLEX);
    test_model(&golden_models_v1_1[i]);
  }
  CHECK(golden_model_count_v1_2 > 0);
  for (i = 0; i < golden_model_count_v1_2; ++i) test_model(&golden_models_v1_2[i]);
  test_mirrored_readout();
  CHECK_FINISH();
}
