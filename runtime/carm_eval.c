/* carm_eval: the geometry at one C-arm position (docs/blob-format.md section 5), from the
 * quantities carm_load precomputed. One sine and one cosine per angle (carm_sincosd.h), one 3x3
 * product. */
#include "carm_internal.h"
#include "carm_sincosd.h"

#include <string.h>

/* One row of the Horner scheme in x: (hu, hv) = sum over i of r[i] x^(n - i), i = 0 .. n,
 * n <= 6. Straight-line: each case falls through to the next lower power. */
static inline void horner_row(const carm_real (*r)[2], int n, carm_real x, carm_real *hu,
                              carm_real *hv) {
  const carm_real(*e)[2] = r + n; /* the constant term; case s adds r[n - s + 1] = e[1 - s] */
  carm_real u = r[0][0], v = r[0][1];
  switch (n) {
  case 6: u = u * x + e[-5][0]; v = v * x + e[-5][1]; /* fall through */
  case 5: u = u * x + e[-4][0]; v = v * x + e[-4][1]; /* fall through */
  case 4: u = u * x + e[-3][0]; v = v * x + e[-3][1]; /* fall through */
  case 3: u = u * x + e[-2][0]; v = v * x + e[-2][1]; /* fall through */
  case 2: u = u * x + e[-1][0]; v = v * x + e[-1][1]; /* fall through */
  case 1: u = u * x + e[0][0]; v = v * x + e[0][1]; /* fall through */
  default: break;
  }
  *hu = u;
  *hv = v;
}

/* u0 and v0 together from load_poly's interleaved layout: one pass over the coefficients,
 * two independent chains for the pipeline. The rows are stored from the highest power of
 * y (shortest row) down; they are read here from y^0 (the longest row, of length deg) up, so
 * that the switch on the degree can enter at the first row and fall through the others,
 * with no loop: the polynomial of each degree is straight-line code. */
static void eval_pp(const carm_model *m, carm_real x, carm_real y, carm_real *u0,
                    carm_real *v0) {
  const int deg = (int)m->deg_pp;
  /* row of y^k starts after the rows of y^deg .. y^(k+1), of lengths 1 .. deg - k */
  const carm_real(*c)[2] = m->cuv + (size_t)deg * (deg + 1) / 2;
  carm_real su = 0, sv = 0, yk = 1, hu, hv;
/* the row of degree n in x, times y^k; then on to the next, shorter row */
#define CARM__PP_ROW(n)                 \
  horner_row(c, n, x, &hu, &hv);        \
  su += yk * hu;                        \
  sv += yk * hv;                        \
  yk *= y;                              \
  c -= n
  switch (deg) {
  case 6: CARM__PP_ROW(6); /* fall through */
  case 5: CARM__PP_ROW(5); /* fall through */
  case 4: CARM__PP_ROW(4); /* fall through */
  case 3: CARM__PP_ROW(3); /* fall through */
  case 2: CARM__PP_ROW(2); /* fall through */
  case 1: CARM__PP_ROW(1); /* fall through */
  default: CARM__PP_ROW(0); break;
  }
#undef CARM__PP_ROW
  *u0 = su;
  *v0 = sv;
}

/* Index of the stored view nearest to (alpha, beta), lowest index on a tie, among those
 * within sid_tol of sid (PER_VIEW) or all (M1); -1 when none qualifies. */
static int nearest_view(const carm_model *m, carm_real alpha, carm_real beta, carm_real sid,
                        carm_real *dist) {
  int best = -1;
  carm_real best_d2 = 0;
  uint32_t j;
  for (j = 0; j < m->n_table; ++j) {
    carm_real da, db, d2;
    if (m->kind == CARM_KIND_PER_VIEW) {
      if (CARM__FABS(sid - m->table.pv.key[j][2]) > m->sid_tol) continue;
      da = alpha - m->table.pv.key[j][0];
      db = beta - m->table.pv.key[j][1];
    } else {
      da = alpha - m->table.m1.key[j][0];
      db = beta - m->table.m1.key[j][1];
    }
    d2 = da * da + db * db;
    if (best < 0 || d2 < best_d2) {
      best_d2 = d2;
      best = (int)j;
    }
  }
  *dist = CARM__SQRT(best_d2);
  return best;
}

/* Row e of E times B = [G row 0; B1; B2] into row, and e . (-p0, d1, d2) + q into *c. */
static inline void chain_row(const carm_real e[3], const carm_real G[9], const carm_real B1[3],
                             const carm_real B2[3], carm_real p0, carm_real d1, carm_real d2,
                             carm_real q, carm_real row[3], carm_real *c) {
  row[0] = e[0] * G[0] + e[1] * B1[0] + e[2] * B2[0];
  row[1] = e[0] * G[1] + e[1] * B1[1] + e[2] * B2[1];
  row[2] = e[0] * G[2] + e[1] * B1[2] + e[2] * B2[2];
  *c = (q - e[0] * p0) + e[1] * d1 + e[2] * d2;
}

/* R, t and the source of the kinematic chain: T_w_cam = E0 Ealpha Ebeta [Eac | 0]. Written
 * out element by element: a 3x3 loop costs as much in control as in arithmetic. */
static void chain(const carm_model *m, carm_real sa, carm_real ca, carm_real sb, carm_real cb,
                  carm_real Rwc[9], carm_real c_w[3]) {
  const carm_real *KA = m->KA, *KB = m->KB, *KC = m->KC, *G = m->Eac;
  carm_real E[9], B1[3], B2[3], d1, d2;
  int i;
  /* E = E0_R Ra, three entries per step (a 9-step loop is mostly control) */
  for (i = 0; i < 9; i += 3) {
    E[i] = KA[i] + ca * KB[i] + sa * KC[i];
    E[i + 1] = KA[i + 1] + ca * KB[i + 1] + sa * KC[i + 1];
    E[i + 2] = KA[i + 2] + ca * KB[i + 2] + sa * KC[i + 2];
  }
  /* B = Rx(beta) Eac: row 0 is Eac's, rows 1 and 2 mix Eac's rows 1 and 2 */
  B1[0] = cb * G[3] - sb * G[6];
  B1[1] = cb * G[4] - sb * G[7];
  B1[2] = cb * G[5] - sb * G[8];
  B2[0] = sb * G[3] + cb * G[6];
  B2[1] = sb * G[4] + cb * G[7];
  B2[2] = sb * G[5] + cb * G[8];
  /* c_w = E0_R (Ra (tb - p) + p) + E0_t = E (tb - p) + q, tb = (0, r sin b, r (1 - cos b)) */
  d1 = m->r * sb - m->p[1];
  d2 = (m->r - m->r * cb) - m->p[2];
  /* Rwc = E B and c_w, row by row; three rows written out (a 3-step loop is mostly control) */
  chain_row(E, G, B1, B2, m->p[0], d1, d2, m->q[0], Rwc, c_w);
  chain_row(E + 3, G, B1, B2, m->p[0], d1, d2, m->q[1], Rwc + 3, c_w + 1);
  chain_row(E + 6, G, B1, B2, m->p[0], d1, d2, m->q[2], Rwc + 6, c_w + 2);
}

/* FLEX POLY: the monomials x^(n-k) y^k of docs/blob-format.md 3.8 (PPOL's order), terms
 * 0 .. n_terms - 1 at (alpha, beta) into b, from tables of powers; b[0] = 1. */
static void flex_poly_basis(const carm_model *m, carm_real alpha_deg, carm_real beta_deg,
                            carm_real b[CARM_MAX_FLEX_TERMS]) {
  const uint32_t n = m->table.flex.n_terms, order = m->table.flex.order;
  const carm_real x = (alpha_deg - m->table.flex.alpha_c) * m->table.flex.inv_alpha_s;
  const carm_real y = (beta_deg - m->table.flex.beta_c) * m->table.flex.inv_beta_s;
  carm_real xp[CARM_MAX_POLY_DEGREE + 1], yp[CARM_MAX_POLY_DEGREE + 1];
  uint32_t deg, k, j = 0;
  xp[0] = yp[0] = 1;
  for (deg = 1; deg <= order; ++deg) {
    xp[deg] = xp[deg - 1] * x;
    yp[deg] = yp[deg - 1] * y;
  }
  for (deg = 0; j < n; ++deg)
    for (k = 0; k <= deg && j < n; ++k, ++j) b[j] = xp[deg - k] * yp[k];
}

/* v[0 .. width - 1] += bj cf[0 .. width - 1]. Inline and called with a constant width, so
 * that it becomes a few vector multiply-adds. width 10: the nine channels and a pad lane
 * (five SSE2 pairs, not six: the sums are bound by the multiply-add throughput). */
static inline void lanes_add(carm_real v[CARM__FLEX_LANES], const carm_real cf[CARM__FLEX_LANES],
                             carm_real bj, int width) {
  int c;
  for (c = 0; c < width; ++c) v[c] += cf[c] * bj;
}

/* FLEX: the lanes at (alpha, beta): the nine channels, then u0, v0 when fused_pp (lanes
 * 9 .. 11 not summed otherwise). One pass over the terms updates every lane (term-major
 * coefficients), summed in term order as one dot product per channel would be. The lanes
 * start from term 0's coefficients (its basis value is 1 in both bases): zeroing them
 * first compiles to a memset (rep stos on x86-64, tens of cycles to start). GRAVITY: the
 * unit gravity direction in the source-motion frame, g = Rx(beta)^T Rot(axis, alpha)^T g_ref,
 * from the sines and cosines carm_eval already has, its terms kept in registers (they wait
 * for the sines, so they are on the critical path; POLY's basis depends only on the angles
 * and is ready early). */
static void flex_lanes(const carm_model *m, carm_real alpha_deg, carm_real beta_deg,
                       carm_real sa, carm_real ca, carm_real sb, carm_real cb,
                       carm_real v[CARM__FLEX_LANES]) {
  const carm_real(*coef)[CARM__FLEX_LANES] = m->table.flex.coef;
  const uint32_t n = m->table.flex.n_terms;
  int c;
  for (c = 0; c < CARM__FLEX_LANES; ++c) v[c] = coef[0][c];
  if (m->table.flex.basis == 1) {
    carm_real b[CARM_MAX_FLEX_TERMS];
    uint32_t j;
    flex_poly_basis(m, alpha_deg, beta_deg, b);
    if (m->table.flex.fused_pp)
      for (j = 1; j < n; ++j) lanes_add(v, coef[j], b[j], CARM__FLEX_LANES);
    else
      for (j = 1; j < n; ++j) lanes_add(v, coef[j], b[j], 10);
  } else if (n > 1) { /* GRAVITY of order 1 or 2: 4 or 9 terms (zero past the counts) */
    const carm_real *ga = m->table.flex.ga, *gb = m->table.flex.gb, *gc = m->table.flex.gc;
    const carm_real g0 = ga[0] + ca * gb[0] + sa * gc[0];
    const carm_real g1 = ga[1] + ca * gb[1] + sa * gc[1];
    const carm_real g2 = ga[2] + ca * gb[2] + sa * gc[2];
    const carm_real gx = g0, gy = cb * g1 + sb * g2, gz = cb * g2 - sb * g1;
    lanes_add(v, coef[1], gx, 10);
    lanes_add(v, coef[2], gy, 10);
    lanes_add(v, coef[3], gz, 10);
    if (n > 4) {
      lanes_add(v, coef[4], gx * gx, 10);
      lanes_add(v, coef[5], gy * gy, 10);
      lanes_add(v, coef[6], gx * gy, 10);
      lanes_add(v, coef[7], gx * gz, 10);
      lanes_add(v, coef[8], gy * gz, 10);
    }
  }
}

/* FLEX: T_w_cam <- T_w_cam [Exp(rot) | t] applied to the chain's camera -> world rotation
 * Rwc and source c_w, from the channels v (flex_lanes). */
static void flex_correct(const carm_real v[CARM__FLEX_LANES], carm_real Rwc[9],
                         carm_real c_w[3]) {
  carm_real th2, A, B, s;
  int i;
  /* Exp(w) = I + A [w]x + B [w]x^2, A = sin(th) / th, B = (1 - cos(th)) / th^2: series at
   * small angles, in th2 with the reciprocal factorials as constants (multiplications
   * only: a chain of divisions by 6, 20, ... was the longest latency of the evaluation);
   * above, from the half angle (1 - cos th = 2 sin^2(th / 2)) */
  th2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
  if (th2 <= (carm_real)1e-4) {
    /* |th| <= 0.01 rad (flex rotations are ~1e-3): through th^4; the first omitted terms,
     * th^6 / 7! and th^6 / 8!, are below 2e-16 and 2.5e-17, under A's and B's rounding */
    const carm_real th4 = th2 * th2;
    A = (1 - th2 * (carm_real)(1.0 / 6)) + th4 * (carm_real)(1.0 / 120);
    B = ((carm_real)0.5 - th2 * (carm_real)(1.0 / 24)) + th4 * (carm_real)(1.0 / 720);
  } else if (th2 <= (carm_real)0.01) {
    /* |th| <= 0.1 rad: through th^8; the first omitted terms (th^10 / 11!, th^10 / 12!)
     * are below 3e-18 */
    A = 1 + th2 * ((carm_real)(-1.0 / 6) +
                   th2 * ((carm_real)(1.0 / 120) +
                          th2 * ((carm_real)(-1.0 / 5040) + th2 * (carm_real)(1.0 / 362880))));
    B = (carm_real)0.5 +
        th2 * ((carm_real)(-1.0 / 24) +
               th2 * ((carm_real)(1.0 / 720) +
                      th2 * ((carm_real)(-1.0 / 40320) + th2 * (carm_real)(1.0 / 3628800))));
  } else {
    const carm_real th = CARM__SQRT(th2);
    carm_real sh, chh;
    carm__sincosd(th * (carm_real)(90.0 / 3.14159265358979323846), &sh, &chh);
    A = 2 * sh * chh / th;
    B = 2 * (sh / th) * (sh / th);
  }
  /* row r of Rwc Exp(w) = r (1 - B th2) + A (r x w) + B (r . w) w, since r^T [w]x = (r x w)^T
   * and [w]x^2 = w w^T - th2 I: r x w and r . w need no A, B, so they overlap the series */
  s = 1 - B * th2;
  for (i = 0; i < 3; ++i) {
    carm_real *r = Rwc + 3 * i;
    const carm_real x0 = r[1] * v[2] - r[2] * v[1], x1 = r[2] * v[0] - r[0] * v[2],
                    x2 = r[0] * v[1] - r[1] * v[0];
    const carm_real bd = B * (r[0] * v[0] + r[1] * v[1] + r[2] * v[2]);
    c_w[i] += r[0] * v[3] + r[1] * v[4] + r[2] * v[5];
    r[0] = r[0] * s + A * x0 + bd * v[0];
    r[1] = r[1] * s + A * x1 + bd * v[1];
    r[2] = r[2] * s + A * x2 + bd * v[2];
  }
}

/* 1 when every value the pose can get from the model is finite (the slow, exact check). */
static int pose_is_finite(const carm_pose *p) {
  int i, j, ok = 1;
  for (i = 0; i < 3; ++i) {
    for (j = 0; j < 3; ++j) ok &= isfinite(p->K[i][j]) && isfinite(p->R[i][j]);
    for (j = 0; j < 4; ++j) ok &= isfinite(p->P[i][j]) != 0;
    ok &= isfinite(p->t[i]) && isfinite(p->source_w[i]) && isfinite(p->detector_centre_w[i]);
  }
  return ok;
}

/* A mirrored read-out (MODL flag bit 1 or 2): K and P of the proper camera, times the flip F
 * of the image axis, u' = (W - 1) - u or v' = (H - 1) - v: row 0 (row 1) becomes
 * (W - 1) row 2 - row 0 ((H - 1) row 2 - row 1). So fx (fy) turns negative; R, t, the source
 * and the detector centre are the proper camera's (docs/runtime.md, "Mirrored read-outs"). */
static void mirror_readout(const carm_model *m, carm_pose *out) {
  int row, j;
  carm_real n;
  if (m->flags & CARM__FLAG_MIRRORED_U) {
    row = 0;
    n = 2 * m->uc; /* W - 1 */
  } else if (m->flags & CARM__FLAG_MIRRORED_V) {
    row = 1;
    n = 2 * m->vc; /* H - 1 */
  } else {
    return;
  }
  for (j = 0; j < 3; ++j) out->K[row][j] = n * out->K[2][j] - out->K[row][j];
  for (j = 0; j < 4; ++j) out->P[row][j] = n * out->P[2][j] - out->P[row][j];
}

/* One test for all outputs: a sum is NaN or infinite when any term is. R is left out: its
 * entries are products of validated rotations, |R_ij| <= 1 (FLEX: also for a non-finite
 * rotation vector, whose NaN reaches t and P). Four partial sums keep the dependency chain
 * short. A sum of finite terms may still overflow (absurd magnitudes only): then the exact
 * check decides. f: K[0][0] (FLEX: with K[0][1] and K[1][1]). */
static inline carm_status check_finite_pose(const carm_model *m, carm_pose *out, carm_real f) {
  carm_real s0;
  mirror_readout(m, out);
  s0 = (f + out->K[0][2]) + (out->K[1][2] + out->t[0]) + (out->t[1] + out->t[2]);
  const carm_real s1 = (out->P[0][0] + out->P[0][1]) + (out->P[0][2] + out->P[0][3]) +
                       (out->P[1][0] + out->P[1][1]) + (out->P[1][2] + out->P[1][3]);
  const carm_real s2 = (out->source_w[0] + out->source_w[1]) + out->source_w[2];
  const carm_real s3 = (out->detector_centre_w[0] + out->detector_centre_w[1]) +
                       out->detector_centre_w[2];
  if (!isfinite((s0 + s1) + (s2 + s3)) && !pose_is_finite(out)) {
    memset(out, 0, sizeof *out);
    return CARM_ERR_NONFINITE_RESULT;
  }
  return CARM_OK;
}

/* FLEX's pose: K with fx = f (1 + focal), fy = fx (1 + aspect) and the skew, P = K [R | t],
 * and the detector centre under ((W-1)/2, (H-1)/2) at depth fx * pitch through that K. */
static carm_status flex_pose(const carm_model *m, carm_real f, carm_real focal, carm_real aspect,
                             carm_real skew, carm_real u0, carm_real v0, const carm_real Rwc[9],
                             const carm_real t[3], const carm_real c_w[3], uint32_t flags,
                             carm_pose *out) {
  const carm_real fx = f * (1 + focal), fy = fx * (1 + aspect);
  carm_real yn, centre[3];
  int i;
  if (!(fx > 0 && fy > 0)) {
    /* NaN terms fall through to the finiteness check: not a pose with f <= 0 */
    if (isfinite(fx) && isfinite(fy)) return CARM_ERR_BAD_POSE;
  }
  out->K[0][0] = fx; out->K[0][1] = skew; out->K[0][2] = u0;
  out->K[1][0] = 0;  out->K[1][1] = fy;   out->K[1][2] = v0;
  out->K[2][0] = 0;  out->K[2][1] = 0;    out->K[2][2] = 1;
  for (i = 0; i < 3; ++i) {
    const carm_real r0 = Rwc[3 * i], r1 = Rwc[3 * i + 1], r2 = Rwc[3 * i + 2];
    out->R[0][i] = r0;
    out->R[1][i] = r1;
    out->R[2][i] = r2;
    out->P[0][i] = fx * r0 + skew * r1 + u0 * r2;
    out->P[1][i] = fy * r1 + v0 * r2;
    out->P[2][i] = r2;
    out->t[i] = t[i];
    out->source_w[i] = c_w[i];
  }
  out->P[0][3] = fx * t[0] + skew * t[1] + u0 * t[2];
  out->P[1][3] = fy * t[1] + v0 * t[2];
  out->P[2][3] = t[2];
  /* K^-1 (uc, vc, 1) scaled to depth fx * pitch */
  yn = (m->vc - v0) / fy;
  centre[0] = (m->uc - u0 - skew * yn) * m->pixel_pitch_mm;
  centre[1] = yn * fx * m->pixel_pitch_mm;
  centre[2] = fx * m->pixel_pitch_mm;
  for (i = 0; i < 3; ++i)
    out->detector_centre_w[i] =
        Rwc[3 * i] * centre[0] + Rwc[3 * i + 1] * centre[1] + Rwc[3 * i + 2] * centre[2] + c_w[i];
  out->flags = flags;
  {
    const carm_real k = fy + skew;
    return check_finite_pose(m, out, fx + k);
  }
}

carm_status carm_eval(const carm_model *m, carm_real alpha_deg, carm_real beta_deg,
                      carm_real sid_mm, carm_pose *out) {
  carm_real sa = 0, ca = 1, sb = 0, cb = 1;
  if (!m || !out) return CARM_ERR_NULL_ARGUMENT;
  if (!carm__is_loaded(m)) return CARM_ERR_NOT_LOADED;
  if (!isfinite(alpha_deg) || !isfinite(beta_deg) || !isfinite(sid_mm))
    return CARM_ERR_NONFINITE_INPUT;
  if (m->kind != CARM_KIND_PER_VIEW) { /* in degrees, no libm call (carm_sincosd.h) */
    carm__sincosd(alpha_deg, &sa, &ca);
    carm__sincosd(beta_deg, &sb, &cb);
  }
  return carm__eval_sincos(m, alpha_deg, beta_deg, sid_mm, sa, ca, sb, cb, out);
}

carm_status carm__eval_sincos(const carm_model *m, carm_real alpha_deg, carm_real beta_deg,
                              carm_real sid_mm, carm_real sa, carm_real ca, carm_real sb,
                              carm_real cb, carm_pose *out) {
  carm_real Rwc[9], c_w[3], t[3]; /* Rwc = R^T: camera -> world */
  carm_real f, u0, v0, z;
  carm_real focal = 0, aspect = 0, skew = 0, lanes[CARM__FLEX_LANES]; /* FLEX only */
  carm_real centre[3];
  uint32_t flags = 0;
  int i;

  if (m->kind == CARM_KIND_PER_VIEW) {
    carm_real dist;
    const int j = nearest_view(m, alpha_deg, beta_deg, sid_mm, &dist);
    const carm_real *cam;
    if (j < 0) return CARM_ERR_SID_NOT_CALIBRATED;
    cam = m->table.pv.cam[j];
    f = cam[0];
    u0 = cam[1];
    v0 = cam[2];
    for (i = 0; i < 3; ++i) {
      Rwc[3 * i] = cam[3 + i]; /* Rwc = R^T */
      Rwc[3 * i + 1] = cam[6 + i];
      Rwc[3 * i + 2] = cam[9 + i];
      t[i] = cam[12 + i];
    }
    for (i = 0; i < 3; ++i)
      c_w[i] = -(Rwc[3 * i] * t[0] + Rwc[3 * i + 1] * t[1] + Rwc[3 * i + 2] * t[2]);
    if (dist > m->angle_tol) flags |= CARM_FLAG_NOT_CALIBRATED_VIEW;
  } else {
    if (m->focal_kind == 1) {
      if (CARM__FABS(sid_mm - m->sid_cal_mm) > m->sid_tol) return CARM_ERR_SID_NOT_CALIBRATED;
      f = m->f_px;
    } else {
      f = m->k_px_per_mm * (sid_mm + m->delta_mm);
      if (!(f > 0)) return CARM_ERR_SID_NOT_CALIBRATED; /* sid <= -delta: no real C-arm */
    }
    if (m->kind == CARM_KIND_M1) {
      carm_real dist;
      const int j = nearest_view(m, alpha_deg, beta_deg, sid_mm, &dist);
      if (j < 0) return CARM_ERR_SID_NOT_CALIBRATED; /* unreachable: n_views >= 1 */
      u0 = m->table.m1.pp[j][0];
      v0 = m->table.m1.pp[j][1];
      if (dist > m->angle_tol) flags |= CARM_FLAG_NOT_CALIBRATED_VIEW;
    } else {
      if (m->kind == CARM_KIND_FLEX) flex_lanes(m, alpha_deg, beta_deg, sa, ca, sb, cb, lanes);
      if (m->kind == CARM_KIND_FLEX && m->table.flex.fused_pp) {
        u0 = lanes[CARM_FLEX_CHANNELS];
        v0 = lanes[CARM_FLEX_CHANNELS + 1];
      } else {
        const carm_real x = (alpha_deg - m->alpha_c) * m->inv_alpha_s;
        const carm_real y = (beta_deg - m->beta_c) * m->inv_beta_s;
        eval_pp(m, x, y, &u0, &v0);
      }
    }
    chain(m, sa, ca, sb, cb, Rwc, c_w);
    if (m->kind == CARM_KIND_FLEX) {
      flex_correct(lanes, Rwc, c_w);
      focal = lanes[6];
      aspect = lanes[7];
      skew = lanes[8];
    }
    /* t = -R c_w with R = Rwc^T: column j of Rwc dotted with c_w */
    t[0] = -(Rwc[0] * c_w[0] + Rwc[3] * c_w[1] + Rwc[6] * c_w[2]);
    t[1] = -(Rwc[1] * c_w[0] + Rwc[4] * c_w[1] + Rwc[7] * c_w[2]);
    t[2] = -(Rwc[2] * c_w[0] + Rwc[5] * c_w[1] + Rwc[8] * c_w[2]);
  }

  if (alpha_deg < m->alpha_min || alpha_deg > m->alpha_max || beta_deg < m->beta_min ||
      beta_deg > m->beta_max || sid_mm < m->sid_min || sid_mm > m->sid_max)
    flags |= CARM_FLAG_OUTSIDE_DOMAIN;

  if (m->kind == CARM_KIND_FLEX)
    return flex_pose(m, f, focal, aspect, skew, u0, v0, Rwc, t, c_w, flags, out);

  out->K[0][0] = f;  out->K[0][1] = 0; out->K[0][2] = u0;
  out->K[1][0] = 0;  out->K[1][1] = f; out->K[1][2] = v0;
  out->K[2][0] = 0;  out->K[2][1] = 0; out->K[2][2] = 1;
  for (i = 0; i < 3; ++i) { /* R[j][i] = Rwc[i][j] */
    const carm_real r0 = Rwc[3 * i], r1 = Rwc[3 * i + 1], r2 = Rwc[3 * i + 2];
    out->R[0][i] = r0;
    out->R[1][i] = r1;
    out->R[2][i] = r2;
    out->P[0][i] = f * r0 + u0 * r2;
    out->P[1][i] = f * r1 + v0 * r2;
    out->P[2][i] = r2;
    out->t[i] = t[i];
    out->source_w[i] = c_w[i];
  }
  out->P[0][3] = f * t[0] + u0 * t[2];
  out->P[1][3] = f * t[1] + v0 * t[2];
  out->P[2][3] = t[2];
  /* detector centre: ((uc - u0) pitch, (vc - v0) pitch, f pitch) in the camera frame */
  z = f * m->pixel_pitch_mm;
  centre[0] = (m->uc - u0) * m->pixel_pitch_mm;
  centre[1] = (m->vc - v0) * m->pixel_pitch_mm;
  centre[2] = z;
  out->detector_centre_w[0] = Rwc[0] * centre[0] + Rwc[1] * centre[1] + Rwc[2] * centre[2] + c_w[0];
  out->detector_centre_w[1] = Rwc[3] * centre[0] + Rwc[4] * centre[1] + Rwc[5] * centre[2] + c_w[1];
  out->detector_centre_w[2] = Rwc[6] * centre[0] + Rwc[7] * centre[1] + Rwc[8] * centre[2] + c_w[2];
  out->flags = flags;
  return check_finite_pose(m, out, f);
}
