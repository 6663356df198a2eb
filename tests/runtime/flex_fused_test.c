/* FLEX with u0, v0 fused into the flex sums (carm_load's fused_pp: a POLY basis with
 * PPOL's normalisation and deg_pp <= order) at PPOL degrees the golden blob does not have:
 * deg_pp below the flex order, deg_u != deg_v. The golden flex_poly blob (POLY order 2,
 * PPOL 2 / 2, the same normalisation) gets a new PPOL section; u0 and v0 must be PPOL's
 * polynomials by definition (docs/blob-format.md 3.5, evaluated here term by term), and
 * R, t must not move (the flex channels share the sums). A control with PPOL's alpha_c
 * moved (so not fused) checks the same way. */
#include "blob_builder.h"
#include "carm/carm.h"
#include "check.h"
#include "golden.h"

#include <math.h>
#include <string.h>

#ifdef CARM_SINGLE_PRECISION
#define TOL_PP_PX 2e-3 /* u0 ~ 500 px in float: 3e-5 px per rounding, ~20 terms */
#else
#define TOL_PP_PX TOL_PX
#endif

#define MAX_BLOB 4096

typedef struct ppol {
  uint32_t deg_u, deg_v;
  double norm[4]; /* alpha_c, alpha_s, beta_c, beta_s */
  double cu[28], cv[28];
} ppol;

static uint32_t n_terms(uint32_t deg) { return (deg + 1) * (deg + 2) / 2; }

/* The golden blob with its PPOL section replaced by p; its size, 0 when it does not fit. */
static size_t with_ppol(const golden_model *g, const ppol *p, uint8_t out[MAX_BLOB]) {
  const size_t at = tb_find_section(g->blob, g->blob_size, "PPOL");
  const size_t old_size = at ? tb_get_u32(g->blob + at + 8) : 0;
  const size_t new_size = 40 + 8 * (size_t)(n_terms(p->deg_u) + n_terms(p->deg_v));
  const size_t tail = at + 16 + old_size, size = g->blob_size - old_size + new_size;
  uint8_t *q;
  uint32_t j;
  int i;
  if (at == 0 || size > MAX_BLOB) return 0;
  memcpy(out, g->blob, at + 16);
  tb_put_u32(out + at + 8, (uint32_t)new_size);
  q = out + at + 16;
  tb_put_u32(q, p->deg_u);
  tb_put_u32(q + 4, p->deg_v);
  q += 8;
  for (i = 0; i < 4; ++i, q += 8) tb_put_f64(q, p->norm[i]);
  for (j = 0; j < n_terms(p->deg_u); ++j, q += 8) tb_put_f64(q, p->cu[j]);
  for (j = 0; j < n_terms(p->deg_v); ++j, q += 8) tb_put_f64(q, p->cv[j]);
  memcpy(q, g->blob + tail, g->blob_size - 4 - tail);
  tb_put_u32(out + 12, (uint32_t)size); /* file_size */
  tb_recrc(out, size);
  return size;
}

/* sum over j of c_j x^(n-m) y^m, j = n(n+1)/2 + m (docs/blob-format.md 3.5) */
static double poly_by_definition(const double *c, uint32_t deg, double x, double y) {
  double s = 0;
  uint32_t n, m;
  for (n = 0; n <= deg; ++n)
    for (m = 0; m <= n; ++m) s += c[n * (n + 1) / 2 + m] * pow(x, (double)(n - m)) * pow(y, (double)m);
  return s;
}

static void check_case(const golden_model *g, const carm_model *orig, const ppol *p,
                       uint32_t want_fused, const char *what) {
  static uint8_t buf[MAX_BLOB];
  static carm_model m;
  const size_t size = with_ppol(g, p, buf);
  size_t q, n_checked = 0;
  int i, j;
  double worst = 0;
  if (!CHECK(size > 0) || !CHECK(carm_load(&m, buf, size, NULL) == CARM_OK)) return;
  CHECK_EQ_INT(m.table.flex.fused_pp, want_fused); /* the path meant (a private field) */
  for (q = 0; q < g->n_queries; ++q) {
    const golden_query *gq = &g->queries[q];
    const double x = (gq->alpha_deg - p->norm[0]) / p->norm[1];
    const double y = (gq->beta_deg - p->norm[2]) / p->norm[3];
    carm_pose a, b;
    double u0, v0;
    if (gq->status != 0) continue;
    if (!CHECK(carm_eval(&m, gq->alpha_deg, gq->beta_deg, gq->sid_mm, &a) == CARM_OK) ||
        !CHECK(carm_eval(orig, gq->alpha_deg, gq->beta_deg, gq->sid_mm, &b) == CARM_OK))
      return;
    u0 = poly_by_definition(p->cu, p->deg_u, x, y);
    v0 = poly_by_definition(p->cv, p->deg_v, x, y);
    CHECK_NEAR(a.K[0][2], u0, TOL_PP_PX);
    CHECK_NEAR(a.K[1][2], v0, TOL_PP_PX);
    if (fabs(a.K[0][2] - u0) > worst) worst = fabs(a.K[0][2] - u0);
    if (fabs(a.K[1][2] - v0) > worst) worst = fabs(a.K[1][2] - v0);
    for (i = 0; i < 3; ++i) {
      for (j = 0; j < 3; ++j) CHECK(a.R[i][j] == b.R[i][j]);
      CHECK(a.t[i] == b.t[i]);
    }
    CHECK(a.K[0][0] == b.K[0][0] && a.K[1][1] == b.K[1][1] && a.K[0][1] == b.K[0][1]);
    ++n_checked;
  }
  CHECK(n_checked >= 100);
  printf("# %s: %lu queries, largest |u0, v0 - PPOL by definition| %.3g px\n", what,
         (unsigned long)n_checked, worst);
}

int main(void) {
  const golden_model *g = NULL;
  static carm_model orig;
  size_t i;
  ppol p;
  uint32_t j;
  for (i = 0; i < golden_model_count_v1_1; ++i)
    if (strcmp(golden_models_v1_1[i].name, "flex_poly") == 0) g = &golden_models_v1_1[i];
  if (!CHECK(g != NULL) || !CHECK(carm_load(&orig, g->blob, g->blob_size, NULL) == CARM_OK))
    CHECK_FINISH();
  {
    /* the golden PPOL's normalisation (= FLEX's, so fused), read from the blob */
    const size_t at = tb_find_section(g->blob, g->blob_size, "PPOL");
    if (!CHECK(at != 0)) CHECK_FINISH();
    for (j = 0; j < 4; ++j) p.norm[j] = tb_get_f64(g->blob + at + 16 + 8 + 8 * j);
  }
  for (j = 0; j < 28; ++j) { /* distinct values, so that a swapped index shows */
    p.cu[j] = j == 0 ? 512.25 : 3.0 / (j + 1.5);
    p.cv[j] = j == 0 ? 498.5 : -2.0 / (j + 2.25);
  }
  p.deg_u = 1, p.deg_v = 0;
  check_case(g, &orig, &p, 1, "fused, PPOL 1 / 0 under flex order 2");
  p.deg_u = 0, p.deg_v = 2;
  check_case(g, &orig, &p, 1, "fused, PPOL 0 / 2");
  p.deg_u = 2, p.deg_v = 1;
  check_case(g, &orig, &p, 1, "fused, PPOL 2 / 1");
  p.deg_u = 3, p.deg_v = 2; /* deg_pp 3 > order 2: not fused */
  check_case(g, &orig, &p, 0, "not fused, PPOL 3 / 2 over flex order 2");
  p.norm[0] += 0.5; /* another normalisation: not fused */
  p.deg_u = 2, p.deg_v = 2;
  check_case(g, &orig, &p, 0, "not fused, PPOL alpha_c moved");
  CHECK_FINISH();
}
