#include "blob_builder.h"

#include <string.h>

#include "carm/carm.h"

uint32_t tb_tag(const char *s) {
  return (uint32_t)(unsigned char)s[0] | ((uint32_t)(unsigned char)s[1] << 8) |
         ((uint32_t)(unsigned char)s[2] << 16) | ((uint32_t)(unsigned char)s[3] << 24);
}

void tb_put_u32(uint8_t *p, uint32_t v) {
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
  p[2] = (uint8_t)(v >> 16);
  p[3] = (uint8_t)(v >> 24);
}

static void put_u16(uint8_t *p, uint16_t v) {
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
}

void tb_put_f64(uint8_t *p, double v) {
  uint64_t u;
  int i;
  memcpy(&u, &v, 8);
  for (i = 0; i < 8; ++i) p[i] = (uint8_t)(u >> (8 * i));
}

double tb_get_f64(const uint8_t *p) {
  uint64_t u = 0;
  double d;
  int i;
  for (i = 0; i < 8; ++i) u |= (uint64_t)p[i] << (8 * i);
  memcpy(&d, &u, 8);
  return d;
}

void tb_default(tb_model *m, uint32_t kind) {
  int i;
  memset(m, 0, sizeof *m);
  m->version_major = 1;
  m->kind = kind;
  m->width = 1024;
  m->height = 768;
  m->pitch = 0.3;
  for (i = 0; i < 9; ++i) m->E0[i] = m->Eac[i] = (i % 4 == 0) ? 1.0 : 0.0;
  m->E0t[2] = -800.0;
  m->r = 800.0;
  m->a[1] = 1.0;
  m->p[2] = 800.0;
  m->focal_kind = kind == CARM_KIND_M3 ? 2u : 1u;
  if (m->focal_kind == 1) {
    m->focal1 = 4000.0;
    m->focal2 = 1000.0;
  } else {
    m->focal1 = 4.0;
    m->focal2 = -10.0;
  }
  m->alpha_s = m->beta_s = 30.0;
  m->cu[0] = 511.5;
  m->cv[0] = 383.5;
  m->dom[0] = -90; m->dom[1] = 90;
  m->dom[2] = -45; m->dom[3] = 45;
  m->dom[4] = 900; m->dom[5] = 1200;
  m->dom[6] = 0.5; m->dom[7] = 0.5;
  m->n_views = 3;
  for (i = 0; i < 3; ++i) {
    m->views[i][0] = -30.0 + 30.0 * i;
    m->views[i][1] = 10.0 * i;
    m->views[i][2] = 1000.0;
  }
  for (i = 0; i < 3; ++i) {
    int k;
    m->rows[i][0] = kind == CARM_KIND_M1 ? 500.0 + i : 4000.0 + 10.0 * i;
    m->rows[i][1] = kind == CARM_KIND_M1 ? 380.0 - i : 510.0 + i;
    m->rows[i][2] = 385.0 + i;
    for (k = 0; k < 9; ++k) m->rows[i][3 + k] = (k % 4 == 0) ? 1.0 : 0.0;
    m->rows[i][12] = 1.0 * i;
    m->rows[i][13] = -2.0 * i;
    m->rows[i][14] = 800.0 + i;
  }
  m->device = "test C-arm";
  m->phantom = "board-27";
  m->fitter_version = "tb 1";
  m->rms = 0.25;
  m->mean = 0.2;
  m->max = 1.5;
}

typedef struct out {
  uint8_t *b;
  size_t cap, pos;
  int overflow;
} out;

static uint8_t *take(out *o, size_t n) {
  uint8_t *p;
  if (o->overflow || n > o->cap - o->pos) {
    o->overflow = 1;
    return NULL;
  }
  p = o->b + o->pos;
  memset(p, 0, n);
  o->pos += n;
  return p;
}

static void u32(out *o, uint32_t v) {
  uint8_t *p = take(o, 4);
  if (p) tb_put_u32(p, v);
}

static void f64(out *o, double v) {
  uint8_t *p = take(o, 8);
  if (p) tb_put_f64(p, v);
}

static void f64s(out *o, const double *v, size_t n) {
  size_t i;
  for (i = 0; i < n; ++i) f64(o, v[i]);
}

static void str(out *o, const char *s) {
  const size_t n = s ? strlen(s) : 0;
  uint8_t *p = take(o, 2 + n);
  if (p) {
    put_u16(p, (uint16_t)n);
    if (n) memcpy(p + 2, s, n);
  }
}

/* Opens a section; returns the header offset. The size is patched by end_section. */
static size_t begin_section(out *o, const char *tag, uint32_t flags) {
  const size_t at = o->pos;
  u32(o, tb_tag(tag));
  u32(o, flags);
  u32(o, 0);
  u32(o, 0);
  return at;
}

static void end_section(out *o, size_t at) {
  if (!o->overflow) tb_put_u32(o->b + at + 8, (uint32_t)(o->pos - at - 16));
}

static int wants(const tb_model *m, int s, int required) {
  if (m->omit & (1u << s)) return 0;
  return required || (m->force & (1u << s)) != 0;
}

size_t tb_write(const tb_model *m, uint8_t *buf, size_t cap, tb_layout *layout) {
  out o;
  tb_layout lay;
  const int pv = m->kind == CARM_KIND_PER_VIEW, m1 = m->kind == CARM_KIND_M1;
  uint32_t count = 0, i;
  size_t at;
  memset(&lay, 0, sizeof lay);
  o.b = buf;
  o.cap = cap;
  o.pos = 0;
  o.overflow = 0;
  {
    static const uint8_t magic[8] = {0x89, 0x43, 0x41, 0x52, 0x4D, 0x0D, 0x0A, 0x1A};
    uint8_t *p = take(&o, 24);
    if (!p) return 0;
    memcpy(p, magic, 8);
    put_u16(p + 8, m->version_major);
    put_u16(p + 10, m->version_minor);
  }
  if (wants(m, TB_MODL, 1)) {
    at = lay.section[TB_MODL] = begin_section(&o, "MODL", 1);
    u32(&o, m->kind);
    u32(&o, m->modl_flags);
    u32(&o, m->width);
    u32(&o, m->height);
    f64(&o, m->pitch);
    end_section(&o, at);
    ++count;
  }
  if (wants(m, TB_DOMN, 1)) {
    at = lay.section[TB_DOMN] = begin_section(&o, "DOMN", 1);
    f64s(&o, m->dom, 8);
    u32(&o, m->n_views);
    u32(&o, 0);
    for (i = 0; i < m->n_views && i < TB_MAX_VIEWS; ++i) f64s(&o, m->views[i], 3);
    end_section(&o, at);
    ++count;
  }
  if (wants(m, TB_KINE, !pv)) {
    at = lay.section[TB_KINE] = begin_section(&o, "KINE", 1);
    f64s(&o, m->E0, 9);
    f64s(&o, m->E0t, 3);
    f64(&o, m->r);
    f64s(&o, m->a, 3);
    f64s(&o, m->p, 3);
    f64s(&o, m->Eac, 9);
    end_section(&o, at);
    ++count;
  }
  if (wants(m, TB_INTR, !pv)) {
    at = lay.section[TB_INTR] = begin_section(&o, "INTR", 1);
    u32(&o, m->focal_kind);
    u32(&o, 0);
    f64(&o, m->focal1);
    f64(&o, m->focal2);
    end_section(&o, at);
    ++count;
  }
  if (wants(m, TB_PPOL, !pv && !m1)) {
    const uint32_t du = m->deg_u <= 6 ? m->deg_u : 6, dv = m->deg_v <= 6 ? m->deg_v : 6;
    at = lay.section[TB_PPOL] = begin_section(&o, "PPOL", 1);
    u32(&o, m->deg_u);
    u32(&o, m->deg_v);
    f64(&o, m->alpha_c);
    f64(&o, m->alpha_s);
    f64(&o, m->beta_c);
    f64(&o, m->beta_s);
    f64s(&o, m->cu, (du + 1) * (du + 2) / 2);
    f64s(&o, m->cv, (dv + 1) * (dv + 2) / 2);
    end_section(&o, at);
    ++count;
  }
  if (wants(m, TB_VIEW, pv || m1)) {
    const uint32_t cols = pv ? 15 : 2;
    at = lay.section[TB_VIEW] = begin_section(&o, "VIEW", 1);
    u32(&o, m->n_views);
    u32(&o, cols);
    for (i = 0; i < m->n_views && i < TB_MAX_VIEWS; ++i) f64s(&o, m->rows[i], cols);
    end_section(&o, at);
    ++count;
  }
  if (wants(m, TB_META, m->with_meta)) {
    uint8_t *p;
    at = lay.section[TB_META] = begin_section(&o, "META", 0);
    p = take(&o, 8);
    if (p) tb_put_u32(p, 1765000000u);
    p = take(&o, 32);
    if (p) memset(p, 0xAB, 32);
    f64(&o, m->rms);
    f64(&o, m->mean);
    f64(&o, m->max);
    u32(&o, 1234);
    u32(&o, 5);
    u32(&o, 42);
    u32(&o, 0);
    str(&o, m->device);
    str(&o, m->phantom);
    str(&o, m->fitter_version);
    end_section(&o, at);
    ++count;
  }
  if (m->extra_tag) {
    at = lay.section[TB_EXTRA] = begin_section(&o, "XXXX", m->extra_flags);
    if (!o.overflow) tb_put_u32(o.b + at, m->extra_tag);
    take(&o, m->extra_size);
    end_section(&o, at);
    ++count;
  }
  take(&o, 4);
  if (o.overflow) return 0;
  tb_put_u32(buf + 12, (uint32_t)o.pos);
  tb_put_u32(buf + 16, count);
  tb_recrc(buf, o.pos);
  lay.size = o.pos;
  if (layout) *layout = lay;
  return o.pos;
}

void tb_recrc(uint8_t *buf, size_t size) {
  if (size >= 4) tb_put_u32(buf + size - 4, carm_crc32(buf, size - 4));
}

uint32_t tb_get_u32(const uint8_t *p) {
  return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

size_t tb_find_section(const uint8_t *blob, size_t size, const char *tag) {
  size_t pos = 24;
  while (size >= 4 && pos + 16 <= size - 4) {
    if (memcmp(blob + pos, tag, 4) == 0) return pos;
    pos += 16 + (size_t)tb_get_u32(blob + pos + 8);
  }
  return 0;
}
