/* FLEX's rotation correction at every branch of carm_eval's Exp(rot): the short series
 * (|rot| <= 0.01 rad), the long series (<= 0.1 rad), the half-angle sines above, and both
 * sides of each boundary. The golden flex queries have rotations of ~1e-3 rad only.
 *
 * Each golden FLEX blob is rewritten with a constant rotation w (rot.x, rot.y, rot.z: term 0
 * = w, every other term 0; re-CRC) and once with w = 0. docs/blob-format.md 5.9 gives
 * T_w_cam = T_rigid [Exp(w) | t], so R(w) = Exp(w)^T R(0), with Exp(w) computed here by
 * Rodrigues' formula from libm's sin and cos (not the runtime's series or degree sines);
 * the source and K do not depend on w. */
#include "blob_builder.h"
#include "carm/carm.h"
#include "check.h"
#include "golden.h"

#include <math.h>
#include <string.h>

#ifdef CARM_SINGLE_PRECISION
/* R's entries are of order 1; float keeps 6e-8 relative, a few roundings through the
 * chain and the correction, against R(0) also rounded */
#define TOL_EXP_R 2e-6
#define TOL_SOURCE_MM 1e-3 /* source ~1e3 mm, float: 6e-5 mm per rounding */
#else
/* 45 ulp at 1 (5.5e-16 measured). Tighter than TOL_EXACT on purpose: an error dA in A moves
 * R by about dA |w|, so dropping the short series' th^4 term shows only as 7e-13, the long
 * series' th^6 term off by 1 % as 1.4e-13 (both seen to fail here) */
#define TOL_EXP_R 1e-14
#define TOL_SOURCE_MM TOL_MM
#endif

#define MAX_BLOB 4096

/* blob with rot.x, rot.y, rot.z = w at every (alpha, beta); 0 when it cannot. */
static int load_with_rotation(const golden_model *g, const double w[3], carm_model *m) {
  uint8_t buf[MAX_BLOB];
  size_t flex, coef;
  int ch;
  uint32_t j;
  if (g->blob_size > sizeof buf) return 0;
  memcpy(buf, g->blob, g->blob_size);
  flex = tb_find_section(buf, g->blob_size, "FLEX");
  if (flex == 0) return 0;
  flex += 16; /* the payload */
  coef = flex + 128;
  for (ch = 0; ch < 3; ++ch) {
    const uint32_t n = tb_get_u32(buf + flex + 88 + 4 * ch);
    if (n == 0) return 0; /* the channel must be present to carry w */
    for (j = 0; j < n; ++j) tb_put_f64(buf + coef + 8 * j, j == 0 ? w[ch] : 0.0);
    coef += 8 * n;
  }
  tb_recrc(buf, g->blob_size);
  return carm_load(m, buf, g->blob_size, NULL) == CARM_OK;
}

/* Exp(w) by Rodrigues: I + sin(th) K + (1 - cos(th)) K^2, K = [w / th]x. */
static void exp_rodrigues(const double w[3], double E[3][3]) {
  const double th = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  const double k[3] = {w[0] / th, w[1] / th, w[2] / th};
  const double K[3][3] = {{0, -k[2], k[1]}, {k[2], 0, -k[0]}, {-k[1], k[0], 0}};
  const double s = sin(th), c1 = 1 - cos(th);
  int i, j, l;
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j) {
      double k2 = 0;
      for (l = 0; l < 3; ++l) k2 += K[i][l] * K[l][j];
      E[i][j] = (i == j) + s * K[i][j] + c1 * k2;
    }
}

static void test_model(const golden_model *g) {
  /* |w| on both sides of 0.01 and 0.1 rad (the branch points), inside each branch, and up
   * to near pi; one direction with all three components */
  static const double mags[] = {1e-6, 1e-3, 0.0099999, 0.01, 0.0100001, 0.05,
                                0.0999999, 0.1, 0.1000001, 0.5, 2.0, 3.1};
  static const double dir[3] = {0.6, -0.48, 0.64};
  static const double zero[3] = {0, 0, 0};
  static carm_model m0, mw; /* static: 19.6 KB each (the emulated targets' stacks) */
  size_t k, q, n_checked = 0;
  int i, j;
  double worst = 0;
  if (!CHECK(load_with_rotation(g, zero, &m0))) return;
  for (k = 0; k < sizeof mags / sizeof mags[0]; ++k) {
    const double w[3] = {mags[k] * dir[0], mags[k] * dir[1], mags[k] * dir[2]};
    double E[3][3];
    if (!CHECK(load_with_rotation(g, w, &mw))) return;
    exp_rodrigues(w, E);
    for (q = 0; q < g->n_queries && q < 40; ++q) {
      const golden_query *gq = &g->queries[q];
      carm_pose p0, pw;
      if (gq->status != 0) continue;
      if (!CHECK(carm_eval(&m0, gq->alpha_deg, gq->beta_deg, gq->sid_mm, &p0) == CARM_OK) ||
          !CHECK(carm_eval(&mw, gq->alpha_deg, gq->beta_deg, gq->sid_mm, &pw) == CARM_OK))
        return;
      for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
          /* R(w) = Exp(w)^T R(0): (E^T R0)_ij = sum_l E_li R0_lj */
          const double want = E[0][i] * p0.R[0][j] + E[1][i] * p0.R[1][j] + E[2][i] * p0.R[2][j];
          const double e = fabs(pw.R[i][j] - want);
          if (e > worst) worst = e;
          CHECK_NEAR(pw.R[i][j], want, TOL_EXP_R);
          CHECK(pw.K[i][j] == p0.K[i][j]);
        }
        CHECK_NEAR(pw.source_w[i], p0.source_w[i], TOL_SOURCE_MM);
      }
      ++n_checked;
    }
  }
  CHECK(n_checked >= 10 * sizeof mags / sizeof mags[0]);
  printf("# %s: %lu poses at %lu rotation sizes, largest |R - Exp(w)^T R(0)| %.3g\n", g->name,
         (unsigned long)n_checked, (unsigned long)(sizeof mags / sizeof mags[0]), worst);
}

int main(void) {
  size_t i;
  CHECK(golden_model_count_v1_1 > 0);
  for (i = 0; i < golden_model_count_v1_1; ++i) test_model(&golden_models_v1_1[i]);
  CHECK_FINISH();
}
