/* carm_load: parse and validate a .carm blob (docs/blob-format.md sections 2-4), then fill
 * the model with what evaluation needs, precomputed. Every read goes through one
 * bounds-checked cursor; every count is checked against a limit before it bounds a loop. */
#include "carm_internal.h"

#include <string.h>

#define HEADER_SIZE 24u
#define SECTION_HEADER_SIZE 16u
#define MIN_FILE_SIZE 32u
#define MAX_SECTIONS 64u
#define FORMAT_MAX_VIEWS 1024u
#define ROTATION_TOL 1e-9
#define AXIS_TOL 1e-9
#define MAX_ANGLE_DEG 360.0 /* DOMN angles: |angle| <= one turn (section 3.5) */
#define MAX_STRING_BYTES 255u

/* The sections this reader knows, in the order it interprets them. */
enum { S_MODL, S_DOMN, S_KINE, S_INTR, S_PPOL, S_FLEX, S_VIEW, S_META, S_COUNT };

typedef struct section_ref {
  int present;
  size_t header;  /* offset of the section header */
  size_t payload; /* offset of the payload */
  size_t size;    /* payload_size */
} section_ref;

typedef struct cursor {
  const uint8_t *base; /* start of the blob: offsets are absolute */
  size_t pos, end;
} cursor;

typedef struct loader {
  const uint8_t *b;
  size_t size;
  size_t *bad_offset;
  section_ref sec[S_COUNT];
} loader;

static carm_status fail(const loader *l, carm_status status, size_t offset) {
  if (l->bad_offset) *l->bad_offset = offset;
  return status;
}

#define TRY(expr)                            \
  do {                                       \
    carm_status try_status_ = (expr);        \
    if (try_status_ != CARM_OK) return try_status_; \
  } while (0)

static uint16_t le16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static uint32_t le32(const uint8_t *p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint64_t le64(const uint8_t *p) {
  return (uint64_t)le32(p) | ((uint64_t)le32(p + 4) << 32);
}

static double f64_from_bits(uint64_t bits) {
  double d;
  memcpy(&d, &bits, sizeof d);
  return d;
}

static int can_read(const cursor *c, size_t n) { return c->pos <= c->end && n <= c->end - c->pos; }

static cursor section_cursor(const loader *l, int s) {
  cursor c;
  c.base = l->b;
  c.pos = l->sec[s].payload;
  c.end = l->sec[s].payload + l->sec[s].size;
  return c;
}

static carm_status read_u32(const loader *l, cursor *c, uint32_t *v) {
  if (!can_read(c, 4)) return fail(l, CARM_ERR_SECTION_SIZE, c->pos);
  *v = le32(c->base + c->pos);
  c->pos += 4;
  return CARM_OK;
}

/* A value stored as carm_real must also fit a float in the single-precision build. */
static int fits_real(double v) {
#ifdef CARM_SINGLE_PRECISION
  return fabs(v) <= 3.4028234663852886e38;
#else
  (void)v;
  return 1;
#endif
}

/* A finite f64 that lies in [lo, hi] (lo_open / hi_open make that end exclusive). */
typedef struct range {
  double lo, hi;
  int lo_open, hi_open;
} range;

#define REAL_MAX_F64 1.7976931348623157e308
static const range ANY = {-REAL_MAX_F64, REAL_MAX_F64, 0, 0};
static const range POSITIVE = {0.0, REAL_MAX_F64, 1, 0};
static const range NON_NEGATIVE = {0.0, REAL_MAX_F64, 0, 0};
static const range ANGLE = {-MAX_ANGLE_DEG, MAX_ANGLE_DEG, 0, 0};

static carm_status read_f64(const loader *l, cursor *c, range r, double *v) {
  double d;
  if (!can_read(c, 8)) return fail(l, CARM_ERR_SECTION_SIZE, c->pos);
  d = f64_from_bits(le64(c->base + c->pos));
  if (!isfinite(d) || !fits_real(d) || d < r.lo || d > r.hi || (r.lo_open && d == r.lo) ||
      (r.hi_open && d == r.hi))
    return fail(l, CARM_ERR_BAD_VALUE, c->pos);
  *v = d;
  c->pos += 8;
  return CARM_OK;
}

static carm_status read_f64s(const loader *l, cursor *c, range r, double *v, size_t n) {
  size_t i;
  for (i = 0; i < n; ++i) TRY(read_f64(l, c, r, &v[i]));
  return CARM_OK;
}

/* 9 finite values forming a rotation: max |R^T R - I| <= 1e-9 and det R > 0. */
static carm_status read_rotation(const loader *l, cursor *c, double R[9]) {
  const size_t start = c->pos;
  double det;
  int i, j, k;
  TRY(read_f64s(l, c, ANY, R, 9));
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j) {
      double s = 0.0;
      for (k = 0; k < 3; ++k) s += R[3 * k + i] * R[3 * k + j];
      if (!(fabs(s - (i == j ? 1.0 : 0.0)) <= ROTATION_TOL))
        return fail(l, CARM_ERR_NOT_ROTATION, start);
    }
  det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
        R[2] * (R[3] * R[7] - R[4] * R[6]);
  if (!(det > 0.0)) return fail(l, CARM_ERR_NOT_ROTATION, start);
  return CARM_OK;
}

static carm_status expect_zero_u32(const loader *l, cursor *c) {
  uint32_t v;
  TRY(read_u32(l, c, &v));
  if (v != 0) return fail(l, CARM_ERR_RESERVED, c->pos - 4);
  return CARM_OK;
}

static carm_status expect_size(const loader *l, int s, size_t expected) {
  if (l->sec[s].size != expected) return fail(l, CARM_ERR_SECTION_SIZE, l->sec[s].header + 8);
  return CARM_OK;
}

static carm_status expect_min_size(const loader *l, int s, size_t minimum) {
  if (l->sec[s].size < minimum) return fail(l, CARM_ERR_SECTION_SIZE, l->sec[s].header + 8);
  return CARM_OK;
}

/* ---- header, CRC, framing -------------------------------------------------------------- */

static int known_section(uint32_t tag, int *index, int *critical) {
  static const char names[S_COUNT][4] = {
      {'M', 'O', 'D', 'L'}, {'D', 'O', 'M', 'N'}, {'K', 'I', 'N', 'E'}, {'I', 'N', 'T', 'R'},
      {'P', 'P', 'O', 'L'}, {'F', 'L', 'E', 'X'}, {'V', 'I', 'E', 'W'}, {'M', 'E', 'T', 'A'}};
  int s;
  for (s = 0; s < S_COUNT; ++s)
    if (tag == le32((const uint8_t *)names[s])) {
      *index = s;
      *critical = s != S_META;
      return 1;
    }
  return 0;
}

static carm_status check_header_and_framing(loader *l, uint32_t *version_minor) {
  static const uint8_t magic[8] = {0x89, 0x43, 0x41, 0x52, 0x4D, 0x0D, 0x0A, 0x1A};
  const uint8_t *b = l->b;
  uint32_t tags[MAX_SECTIONS];
  uint32_t count, i, j;
  size_t pos, end;

  if (l->size < MIN_FILE_SIZE) return fail(l, CARM_ERR_TRUNCATED, l->size);
  for (i = 0; i < 8; ++i)
    if (b[i] != magic[i]) return fail(l, CARM_ERR_BAD_MAGIC, i);
  if (le16(b + 8) != 1) return fail(l, CARM_ERR_UNSUPPORTED_VERSION, 8);
  *version_minor = le16(b + 10);
  if ((size_t)le32(b + 12) != l->size || l->size > 0xFFFFFFFFu)
    return fail(l, CARM_ERR_FILE_SIZE, 12);
  if (carm_crc32(b, l->size - 4) != le32(b + l->size - 4))
    return fail(l, CARM_ERR_CRC, l->size - 4);

  count = le32(b + 16);
  if (count < 1 || count > MAX_SECTIONS) return fail(l, CARM_ERR_FRAMING, 16);
  if (le32(b + 20) != 0) return fail(l, CARM_ERR_RESERVED, 20);

  pos = HEADER_SIZE;
  end = l->size - 4;
  for (i = 0; i < count; ++i) {
    uint32_t tag, flags, payload, reserved;
    int index = 0, critical = 0;
    if (end - pos < SECTION_HEADER_SIZE) return fail(l, CARM_ERR_FRAMING, pos);
    tag = le32(b + pos);
    flags = le32(b + pos + 4);
    payload = le32(b + pos + 8);
    reserved = le32(b + pos + 12);
    for (j = 0; j < 4; ++j) /* a tag is four printable ASCII characters */
      if (b[pos + j] < 0x20 || b[pos + j] > 0x7E) return fail(l, CARM_ERR_FRAMING, pos + j);
    if (payload > end - pos - SECTION_HEADER_SIZE) return fail(l, CARM_ERR_FRAMING, pos + 8);
    if (flags & ~1u) return fail(l, CARM_ERR_RESERVED, pos + 4);
    if (reserved != 0) return fail(l, CARM_ERR_RESERVED, pos + 12);
    for (j = 0; j < i; ++j)
      if (tags[j] == tag) return fail(l, CARM_ERR_DUPLICATE_SECTION, pos);
    tags[i] = tag;
    if (known_section(tag, &index, &critical)) {
      if ((int)(flags & 1u) != critical) return fail(l, CARM_ERR_CRITICAL_FLAG, pos + 4);
      l->sec[index].present = 1;
      l->sec[index].header = pos;
      l->sec[index].payload = pos + SECTION_HEADER_SIZE;
      l->sec[index].size = payload;
    } else if (flags & 1u) {
      return fail(l, CARM_ERR_UNKNOWN_CRITICAL, pos);
    }
    if (i == 0 && !(l->sec[S_MODL].present && l->sec[S_MODL].header == pos))
      return fail(l, CARM_ERR_MISSING_SECTION, pos);
    pos += SECTION_HEADER_SIZE + payload;
  }
  if (pos != end) return fail(l, CARM_ERR_FRAMING, pos);
  return CARM_OK;
}

/* Required (1) / forbidden (-1) / optional (0) sections per kind, rows M1 .. FLEX. */
static carm_status check_section_set(const loader *l, uint32_t kind) {
  static const signed char rule[6][S_COUNT] = {
      /*  MODL DOMN KINE INTR PPOL FLEX VIEW META */
      {1, 1, 1, 1, -1, -1, 1, 0},   /* M1 */
      {1, 1, 1, 1, 1, -1, -1, 0},   /* M2 */
      {1, 1, 1, 1, 1, -1, -1, 0},   /* M3 */
      {1, 1, 1, 1, 1, -1, -1, 0},   /* DUMAY */
      {1, 1, -1, -1, -1, -1, 1, 0}, /* PER_VIEW */
      {1, 1, 1, 1, 1, 1, -1, 0}     /* FLEX */
  };
  int s;
  for (s = 0; s < S_COUNT; ++s) {
    const int want = rule[kind - 1][s];
    if (want > 0 && !l->sec[s].present) return fail(l, CARM_ERR_MISSING_SECTION, 16);
    if (want < 0 && l->sec[s].present)
      return fail(l, CARM_ERR_FORBIDDEN_SECTION, l->sec[s].header);
  }
  return CARM_OK;
}

/* ---- sections ------------------------------------------------------------------------- */

static carm_status load_modl(const loader *l, carm_model *m) {
  cursor c = section_cursor(l, S_MODL);
  uint32_t v;
  double pitch;
  TRY(expect_size(l, S_MODL, 24));
  TRY(read_u32(l, &c, &v));
  if (v < CARM_KIND_M1 || v > CARM_KIND_FLEX) return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  m->kind = v;
  TRY(read_u32(l, &c, &v));
  if (v & ~7u) return fail(l, CARM_ERR_RESERVED, c.pos - 4);
  /* mirrored in u and in v is a half turn: a writer writes proper (blob-format.md 3.1) */
  if ((v & 6u) == 6u) return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  m->flags = v;
  TRY(read_u32(l, &c, &v));
  if (v < 1 || v > 65535) return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  m->image_width = v;
  TRY(read_u32(l, &c, &v));
  if (v < 1 || v > 65535) return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  m->image_height = v;
  TRY(read_f64(l, &c, POSITIVE, &pitch));
  m->pixel_pitch_mm = (carm_real)pitch;
  m->uc = (carm_real)(0.5 * ((double)m->image_width - 1.0));
  m->vc = (carm_real)(0.5 * ((double)m->image_height - 1.0));
  return CARM_OK;
}

static carm_status load_domn(const loader *l, carm_model *m, double *sid_min) {
  cursor c = section_cursor(l, S_DOMN);
  double d[8];
  uint32_t n, i;
  range r;
  TRY(expect_min_size(l, S_DOMN, 72));
  TRY(read_f64(l, &c, ANGLE, &d[0]));
  r = ANGLE;
  r.lo = d[0];
  TRY(read_f64(l, &c, r, &d[1]));
  TRY(read_f64(l, &c, ANGLE, &d[2]));
  r.lo = d[2];
  TRY(read_f64(l, &c, r, &d[3]));
  TRY(read_f64(l, &c, POSITIVE, &d[4]));
  r = ANY;
  r.lo = d[4];
  TRY(read_f64(l, &c, r, &d[5]));
  TRY(read_f64(l, &c, NON_NEGATIVE, &d[6]));
  TRY(read_f64(l, &c, NON_NEGATIVE, &d[7]));
  TRY(read_u32(l, &c, &n));
  if (n < 1 || n > FORMAT_MAX_VIEWS) return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  if (n > CARM_MAX_VIEWS || (m->kind == CARM_KIND_M1 && n > CARM_MAX_M1_VIEWS) ||
      (m->kind == CARM_KIND_PER_VIEW && n > CARM_MAX_PER_VIEW_VIEWS))
    return fail(l, CARM_ERR_LIMIT, c.pos - 4);
  TRY(expect_zero_u32(l, &c));
  TRY(expect_size(l, S_DOMN, 72 + 24 * (size_t)n));

  m->alpha_min = (carm_real)d[0];
  m->alpha_max = (carm_real)d[1];
  m->beta_min = (carm_real)d[2];
  m->beta_max = (carm_real)d[3];
  m->sid_min = (carm_real)d[4];
  m->sid_max = (carm_real)d[5];
  m->angle_tol = (carm_real)d[6];
  m->sid_tol = (carm_real)d[7];
  m->n_views = n;
  *sid_min = d[4];

  for (i = 0; i < n; ++i) {
    double key[3];
    TRY(read_f64s(l, &c, ANGLE, key, 2));
    TRY(read_f64(l, &c, POSITIVE, &key[2]));
    if (m->kind == CARM_KIND_M1) {
      m->table.m1.key[i][0] = (carm_real)key[0];
      m->table.m1.key[i][1] = (carm_real)key[1];
    } else if (m->kind == CARM_KIND_PER_VIEW) {
      m->table.pv.key[i][0] = (carm_real)key[0];
      m->table.pv.key[i][1] = (carm_real)key[1];
      m->table.pv.key[i][2] = (carm_real)key[2];
    }
  }
  return CARM_OK;
}

static void mat3_mul(const double A[9], const double B[9], double C[9]) {
  int i, j;
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j)
      C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
}

/* Precompute E0_R * Rodrigues(angle * a) = KA + cos(angle) KB + sin(angle) KC with
 * Rodrigues = c I + s [a]x + (1 - c) a a^T (the form Eigen's AngleAxis uses), and
 * q = E0_R p + E0_t, so that eval needs no matrix products but one. */
static carm_status load_kine(const loader *l, carm_model *m) {
  cursor c = section_cursor(l, S_KINE);
  double E0[9], E0t[3], r, a[3], p[3], Eac[9];
  double A[9], X[9], KA[9], KC[9];
  size_t a_offset;
  int i;
  TRY(expect_size(l, S_KINE, 224));
  TRY(read_rotation(l, &c, E0));
  TRY(read_f64s(l, &c, ANY, E0t, 3));
  TRY(read_f64(l, &c, POSITIVE, &r));
  a_offset = c.pos;
  TRY(read_f64s(l, &c, ANY, a, 3));
  if (!(fabs(sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) - 1.0) <= AXIS_TOL))
    return fail(l, CARM_ERR_NOT_ROTATION, a_offset);
  TRY(read_f64s(l, &c, ANY, p, 3));
  TRY(read_rotation(l, &c, Eac));

  for (i = 0; i < 9; ++i) A[i] = a[i / 3] * a[i % 3];
  X[0] = 0.0;   X[1] = -a[2]; X[2] = a[1];
  X[3] = a[2];  X[4] = 0.0;   X[5] = -a[0];
  X[6] = -a[1]; X[7] = a[0];  X[8] = 0.0;
  mat3_mul(E0, A, KA);
  mat3_mul(E0, X, KC);
  for (i = 0; i < 9; ++i) {
    m->KA[i] = (carm_real)KA[i];
    m->KB[i] = (carm_real)(E0[i] - KA[i]);
    m->KC[i] = (carm_real)KC[i];
    m->Eac[i] = (carm_real)Eac[i];
  }
  for (i = 0; i < 3; ++i) {
    m->p[i] = (carm_real)p[i];
    m->q[i] = (carm_real)(E0[3 * i] * p[0] + E0[3 * i + 1] * p[1] + E0[3 * i + 2] * p[2] + E0t[i]);
  }
  m->r = (carm_real)r;
  return CARM_OK;
}

static carm_status load_intr(const loader *l, carm_model *m, double sid_min) {
  cursor c = section_cursor(l, S_INTR);
  uint32_t kind;
  double v1, v2;
  TRY(expect_size(l, S_INTR, 24));
  TRY(read_u32(l, &c, &kind));
  if (!(kind == 1 && m->kind != CARM_KIND_M3) &&
      !(kind == 2 && (m->kind == CARM_KIND_M3 || m->kind == CARM_KIND_DUMAY ||
                      m->kind == CARM_KIND_FLEX)))
    return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  TRY(expect_zero_u32(l, &c));
  TRY(read_f64(l, &c, POSITIVE, &v1));
  if (kind == 1) {
    TRY(read_f64(l, &c, POSITIVE, &v2));
    m->f_px = (carm_real)v1;
    m->sid_cal_mm = (carm_real)v2;
  } else {
    /* f = k (sid + delta) must stay > 0 over [sid_min, sid_max]; it grows with sid. */
    TRY(read_f64(l, &c, ANY, &v2));
    if (!(sid_min + v2 > 0.0)) return fail(l, CARM_ERR_BAD_VALUE, c.pos - 8);
    m->k_px_per_mm = (carm_real)v1;
    m->delta_mm = (carm_real)v2;
  }
  m->focal_kind = kind;
  return CARM_OK;
}

/* Coefficients of one polynomial into column `col` of m->cuv, in the Horner order of degree
 * deg_pp: for m = deg_pp .. 0 (power of y), the coefficients of x^k y^m for k = deg_pp - m
 * .. 0; zero where k + m > deg. Blob index j = n(n+1)/2 + m multiplies x^(n-m) y^m, so
 * x^k y^m is j = (k+m)(k+m+1)/2 + m. */
static carm_status load_poly(const loader *l, cursor *c, uint32_t deg, uint32_t deg_pp,
                             carm_real (*out)[2], int col) {
  double coef[CARM_MAX_POLY_TERMS];
  const size_t n_terms = (size_t)(deg + 1) * (deg + 2) / 2;
  size_t idx = 0;
  int m, k;
  TRY(read_f64s(l, c, ANY, coef, n_terms));
  for (m = (int)deg_pp; m >= 0; --m)
    for (k = (int)deg_pp - m; k >= 0; --k, ++idx)
      out[idx][col] = k + m <= (int)deg ? (carm_real)coef[(k + m) * (k + m + 1) / 2 + m] : 0;
  return CARM_OK;
}

static carm_status load_ppol(const loader *l, carm_model *m) {
  cursor c = section_cursor(l, S_PPOL);
  uint32_t deg_u, deg_v;
  double ac, as, bc, bs;
  TRY(expect_min_size(l, S_PPOL, 40));
  TRY(read_u32(l, &c, &deg_u));
  if (deg_u > CARM_MAX_POLY_DEGREE || (m->kind == CARM_KIND_DUMAY && deg_u != 0))
    return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  TRY(read_u32(l, &c, &deg_v));
  if (deg_v > CARM_MAX_POLY_DEGREE || (m->kind == CARM_KIND_DUMAY && deg_v != 0))
    return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  TRY(expect_size(l, S_PPOL,
                  40 + 8 * ((size_t)(deg_u + 1) * (deg_u + 2) / 2 +
                            (size_t)(deg_v + 1) * (deg_v + 2) / 2)));
  TRY(read_f64(l, &c, ANY, &ac));
  TRY(read_f64(l, &c, POSITIVE, &as));
  TRY(read_f64(l, &c, ANY, &bc));
  TRY(read_f64(l, &c, POSITIVE, &bs));
  m->deg_pp = deg_u > deg_v ? deg_u : deg_v;
  TRY(load_poly(l, &c, deg_u, m->deg_pp, m->cuv, 0));
  TRY(load_poly(l, &c, deg_v, m->deg_pp, m->cuv, 1));
  m->deg_u = deg_u;
  m->deg_v = deg_v;
  m->alpha_c = (carm_real)ac;
  m->inv_alpha_s = (carm_real)(1.0 / as);
  m->beta_c = (carm_real)bc;
  m->inv_beta_s = (carm_real)(1.0 / bs);
  return CARM_OK;
}

/* When FLEX's POLY basis holds PPOL's monomials (the same normalisation, deg_pp <= order),
 * u0 and v0 become lanes 9 and 10 of the flex sums, so that eval computes the monomials
 * once and skips PPOL's Horner pass. PPOL (loaded before FLEX) is read back from cuv: the
 * coefficient of x^k y^i sits in the row of y^i, (deg_pp - i)(deg_pp - i + 1) / 2 entries
 * in, at deg_pp - i - k (load_poly's layout). */
static void fuse_ppol_into_flex(carm_model *m) {
  const int deg = (int)m->deg_pp;
  const uint32_t n_pp = (m->deg_pp + 1) * (m->deg_pp + 2) / 2;
  int n, i;
  if (m->table.flex.basis != 1 || m->table.flex.order < m->deg_pp ||
      m->table.flex.alpha_c != m->alpha_c || m->table.flex.inv_alpha_s != m->inv_alpha_s ||
      m->table.flex.beta_c != m->beta_c || m->table.flex.inv_beta_s != m->inv_beta_s)
    return;
  for (n = 0; n <= deg; ++n)
    for (i = 0; i <= n; ++i) {
      const int k = n - i, row = (deg - i) * (deg - i + 1) / 2;
      const carm_real *uv = m->cuv[row + deg - i - k];
      m->table.flex.coef[n * (n + 1) / 2 + i][CARM_FLEX_CHANNELS] = uv[0];
      m->table.flex.coef[n * (n + 1) / 2 + i][CARM_FLEX_CHANNELS + 1] = uv[1];
    }
  if (m->table.flex.n_terms < n_pp) m->table.flex.n_terms = n_pp;
  m->table.flex.fused_pp = 1;
}

/* FLEX (1.1), in the order of docs/blob-format.md 3.8: sizes and counts, then the values.
 * The coefficients go to m->table.flex term-major (coef[term][channel]) zero-padded to the
 * largest count, and the gravity vectors are split for the alpha rotation, so that eval
 * has no per-channel loop bounds. */
static carm_status load_flex(const loader *l, carm_model *m) {
  cursor c = section_cursor(l, S_FLEX);
  uint32_t basis, order, n_coef[CARM_FLEX_CHANNELS], n_terms, n_max = 0;
  size_t total = 0;
  double norm[4], g[3], a[3], ag;
  int ch, i;
  uint32_t j;
  TRY(expect_min_size(l, S_FLEX, 128));
  TRY(read_u32(l, &c, &basis));
  if (basis != 1 && basis != 2) return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  TRY(read_u32(l, &c, &order));
  if (order > (basis == 1 ? 6u : 2u)) return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  /* POLY: (order + 1)(order + 2) / 2 monomials; GRAVITY: 1, 4, 9 terms */
  n_terms = basis == 1 ? (order + 1) * (order + 2) / 2 : (order + 1) * (order + 1);
  c.pos += 80; /* the reals, read below once the size is known to match */
  for (ch = 0; ch < CARM_FLEX_CHANNELS; ++ch) {
    TRY(read_u32(l, &c, &n_coef[ch]));
    if (n_coef[ch] > n_terms) return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
    if (n_coef[ch] > n_max) n_max = n_coef[ch];
    total += n_coef[ch];
  }
  TRY(expect_zero_u32(l, &c));
  TRY(expect_size(l, S_FLEX, 128 + 8 * total));
  c.pos = l->sec[S_FLEX].payload + 8;
  TRY(read_f64(l, &c, ANY, &norm[0]));
  TRY(read_f64(l, &c, POSITIVE, &norm[1]));
  TRY(read_f64(l, &c, ANY, &norm[2]));
  TRY(read_f64(l, &c, POSITIVE, &norm[3]));
  for (i = 0; i < 2; ++i) { /* gravity_ref, then gravity_axis: unit vectors */
    double *v = i == 0 ? g : a;
    const size_t start = c.pos;
    TRY(read_f64s(l, &c, ANY, v, 3));
    if (!(fabs(sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - 1.0) <= AXIS_TOL))
      return fail(l, CARM_ERR_NOT_ROTATION, start);
  }
  c.pos += 40; /* the counts and the reserved word, checked above */
  for (ch = 0; ch < CARM_FLEX_CHANNELS; ++ch)
    for (j = 0; j < CARM_MAX_FLEX_TERMS; ++j) {
      double v = 0.0;
      if (j < n_coef[ch]) TRY(read_f64(l, &c, ANY, &v));
      m->table.flex.coef[j][ch] = (carm_real)v;
    }
  m->table.flex.basis = basis;
  m->table.flex.order = order;
  m->table.flex.n_terms = n_max;
  m->table.flex.alpha_c = (carm_real)norm[0];
  m->table.flex.inv_alpha_s = (carm_real)(1.0 / norm[1]);
  m->table.flex.beta_c = (carm_real)norm[2];
  m->table.flex.inv_beta_s = (carm_real)(1.0 / norm[3]);
  fuse_ppol_into_flex(m);
  /* Rot(a, alpha)^T g = (a.g) a + cos(alpha) (g - (a.g) a) + sin(alpha) (g x a) */
  ag = a[0] * g[0] + a[1] * g[1] + a[2] * g[2];
  for (i = 0; i < 3; ++i) {
    m->table.flex.ga[i] = (carm_real)(ag * a[i]);
    m->table.flex.gb[i] = (carm_real)(g[i] - ag * a[i]);
  }
  m->table.flex.gc[0] = (carm_real)(g[1] * a[2] - g[2] * a[1]);
  m->table.flex.gc[1] = (carm_real)(g[2] * a[0] - g[0] * a[2]);
  m->table.flex.gc[2] = (carm_real)(g[0] * a[1] - g[1] * a[0]);
  return CARM_OK;
}

static carm_status load_view(const loader *l, carm_model *m) {
  cursor c = section_cursor(l, S_VIEW);
  const uint32_t want_cols = m->kind == CARM_KIND_M1 ? 2u : 15u;
  uint32_t rows, cols, i;
  TRY(expect_min_size(l, S_VIEW, 8));
  TRY(read_u32(l, &c, &rows));
  if (rows != m->n_views) return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  TRY(read_u32(l, &c, &cols));
  if (cols != want_cols) return fail(l, CARM_ERR_BAD_VALUE, c.pos - 4);
  TRY(expect_size(l, S_VIEW, 8 + 8 * (size_t)rows * cols));
  for (i = 0; i < rows; ++i) {
    double row[15];
    int k;
    if (m->kind == CARM_KIND_M1) {
      TRY(read_f64s(l, &c, ANY, row, 2));
      m->table.m1.pp[i][0] = (carm_real)row[0];
      m->table.m1.pp[i][1] = (carm_real)row[1];
    } else {
      TRY(read_f64(l, &c, POSITIVE, &row[0]));
      TRY(read_f64s(l, &c, ANY, &row[1], 2));
      TRY(read_rotation(l, &c, &row[3]));
      TRY(read_f64s(l, &c, ANY, &row[12], 3));
      for (k = 0; k < 15; ++k) m->table.pv.cam[i][k] = (carm_real)row[k];
    }
  }
  m->n_table = rows;
  return CARM_OK;
}

/* 1 when s[0 .. n) is UTF-8 as section 3.7 has it: shortest forms only, no surrogates, at
 * most U+10FFFF, no NUL. */
static int valid_utf8(const uint8_t *s, size_t n) {
  size_t i = 0;
  while (i < n) {
    const uint8_t b = s[i];
    size_t extra, k;
    uint32_t cp;
    if (b == 0) return 0;
    if (b < 0x80) {
      ++i;
      continue;
    }
    if ((b & 0xE0) == 0xC0) {
      extra = 1;
      cp = b & 0x1Fu;
    } else if ((b & 0xF0) == 0xE0) {
      extra = 2;
      cp = b & 0x0Fu;
    } else if ((b & 0xF8) == 0xF0) {
      extra = 3;
      cp = b & 0x07u;
    } else {
      return 0; /* a continuation byte first, or 0xF8 .. 0xFF */
    }
    if (extra >= n - i) return 0;
    for (k = 1; k <= extra; ++k) {
      if ((s[i + k] & 0xC0) != 0x80) return 0;
      cp = (cp << 6) | (s[i + k] & 0x3Fu);
    }
    if ((extra == 1 && cp < 0x80) || (extra == 2 && cp < 0x800) || (extra == 3 && cp < 0x10000) ||
        (cp >= 0xD800 && cp <= 0xDFFF) || cp > 0x10FFFF)
      return 0;
    i += extra + 1;
  }
  return 1;
}

static carm_status load_string(const loader *l, cursor *c, char *out, uint32_t *truncated,
                               uint32_t bit) {
  uint16_t len;
  size_t keep;
  if (!can_read(c, 2)) return fail(l, CARM_ERR_SECTION_SIZE, l->sec[S_META].header + 8);
  len = le16(c->base + c->pos);
  if (len > MAX_STRING_BYTES) return fail(l, CARM_ERR_BAD_VALUE, c->pos);
  c->pos += 2;
  if (!can_read(c, len)) return fail(l, CARM_ERR_SECTION_SIZE, l->sec[S_META].header + 8);
  if (!valid_utf8(c->base + c->pos, len)) return fail(l, CARM_ERR_BAD_VALUE, c->pos);
  keep = len < CARM_META_STRING_CAPACITY - 1 ? len : CARM_META_STRING_CAPACITY - 1;
  /* cut at a character boundary, so that the copy is UTF-8 too */
  while (keep > 0 && keep < len && (c->base[c->pos + keep] & 0xC0) == 0x80) --keep;
  memcpy(out, c->base + c->pos, keep);
  out[keep] = '\0';
  if (keep < len) *truncated |= bit;
  c->pos += len;
  return CARM_OK;
}

static carm_status load_meta(const loader *l, carm_model *m) {
  cursor c = section_cursor(l, S_META);
  uint32_t truncated = 0;
  TRY(expect_min_size(l, S_META, 80));
  m->created_unix_s = (int64_t)le64(c.base + c.pos); /* two's complement on every C99 target we build */
  c.pos += 8;
  memcpy(m->dataset_sha256, c.base + c.pos, 32);
  c.pos += 32;
  TRY(read_f64(l, &c, ANY, &m->rms_px));
  TRY(read_f64(l, &c, ANY, &m->mean_px));
  TRY(read_f64(l, &c, ANY, &m->max_px));
  TRY(read_u32(l, &c, &m->n_points));
  TRY(read_u32(l, &c, &m->n_rejected));
  TRY(read_u32(l, &c, &m->seed));
  TRY(expect_zero_u32(l, &c));
  TRY(load_string(l, &c, m->device, &truncated, 1u));
  TRY(load_string(l, &c, m->phantom, &truncated, 2u));
  TRY(load_string(l, &c, m->fitter_version, &truncated, 4u));
  if (c.pos != c.end) return fail(l, CARM_ERR_SECTION_SIZE, l->sec[S_META].header + 8);
  m->meta_truncated = truncated;
  m->has_meta = 1;
  return CARM_OK;
}

static carm_status load_all(loader *l, carm_model *m) {
  double sid_min = 0.0;
  TRY(check_header_and_framing(l, &m->version_minor));
  TRY(load_modl(l, m));
  TRY(check_section_set(l, m->kind));
  TRY(load_domn(l, m, &sid_min));
  if (l->sec[S_KINE].present) TRY(load_kine(l, m));
  if (l->sec[S_INTR].present) TRY(load_intr(l, m, sid_min));
  if (l->sec[S_PPOL].present) TRY(load_ppol(l, m));
  if (l->sec[S_FLEX].present) TRY(load_flex(l, m));
  if (l->sec[S_VIEW].present) TRY(load_view(l, m));
  if (l->sec[S_META].present) TRY(load_meta(l, m));
  return CARM_OK;
}

carm_status carm_load(carm_model *m, const void *blob, size_t size, size_t *bad_offset) {
  loader l;
  carm_status status;
  if (bad_offset) *bad_offset = 0;
  if (!m) return CARM_ERR_NULL_ARGUMENT;
  memset(m, 0, sizeof *m);
  if (!blob && size != 0) return CARM_ERR_NULL_ARGUMENT;
  memset(&l, 0, sizeof l);
  l.b = (const uint8_t *)blob;
  l.size = size;
  l.bad_offset = bad_offset;
  status = load_all(&l, m);
  if (status != CARM_OK) {
    memset(m, 0, sizeof *m);
    return status;
  }
  m->loaded_magic = CARM__LOADED_MAGIC;
  m->loaded_check = CARM__LOADED_CHECK(m->kind);
  return CARM_OK;
}
