/* A minimal test-only .carm encoder, written from docs/blob-format.md, so that the tests
 * can make valid blobs of every kind and then break one field at a time. Not a product
 * writer (that is the fitter's); golden correctness comes from golden/golden_v1.c. */
#ifndef CARM_BLOB_BUILDER_H
#define CARM_BLOB_BUILDER_H

#include <stddef.h>
#include <stdint.h>

#define TB_MAX_VIEWS 160 /* above the runtime's default limits (128) */
#define TB_CAPACITY (24 + 7 * 16 + 24 + 224 + 24 + 40 + 2 * 8 * 28 + 72 + 24 * TB_MAX_VIEWS + \
                     8 + 8 * 15 * TB_MAX_VIEWS + 80 + 3 * 257 + 64 + 16 + 4)

enum { TB_MODL, TB_DOMN, TB_KINE, TB_INTR, TB_PPOL, TB_VIEW, TB_META, TB_EXTRA, TB_NSEC };

typedef struct tb_model {
  uint16_t version_major, version_minor;
  uint32_t kind, modl_flags, width, height;
  double pitch;
  double E0[9], E0t[3], r, a[3], p[3], Eac[9];
  uint32_t focal_kind;
  double focal1, focal2; /* FIXED: f, sid_cal; LINEAR_SID: k, delta */
  uint32_t deg_u, deg_v;
  double alpha_c, alpha_s, beta_c, beta_s;
  double cu[28], cv[28];
  double dom[8]; /* alpha min/max, beta min/max, sid min/max, angle_tol, sid_tol */
  uint32_t n_views;
  double views[TB_MAX_VIEWS][3];
  double rows[TB_MAX_VIEWS][15]; /* M1: u0, v0; PER_VIEW: f, u0, v0, R, t */
  int with_meta;
  const char *device, *phantom, *fitter_version;
  double rms, mean, max;
  /* an extra section after the others (0 = none) */
  uint32_t extra_tag, extra_flags, extra_size;
  /* sections to leave out (bit i = TB_i), to force in (for forbidden tests) */
  uint32_t omit, force;
} tb_model;

/* Offsets of what tb_write wrote: section header offsets (0 = absent). */
typedef struct tb_layout {
  size_t section[TB_NSEC];
  size_t size;
} tb_layout;

uint32_t tb_tag(const char *four);

/* An ideal model of the given kind (Dumay-like geometry: isocentre at the world origin,
 * source circle radius 800 mm, alpha axis = world y, beta axis = world x), 3 views. */
void tb_default(tb_model *m, uint32_t kind);

/* Encode m into buf (TB_CAPACITY bytes); returns the size, 0 if it does not fit. */
size_t tb_write(const tb_model *m, uint8_t *buf, size_t cap, tb_layout *layout);

/* Rewrite the CRC after an edit. */
void tb_recrc(uint8_t *buf, size_t size);

void tb_put_u32(uint8_t *p, uint32_t v);
void tb_put_f64(uint8_t *p, double v);
double tb_get_f64(const uint8_t *p);
uint32_t tb_get_u32(const uint8_t *p);

/* Offset of the header of the first section with this tag in a framed blob (walking the
 * headers from byte 24), 0 if none. */
size_t tb_find_section(const uint8_t *blob, size_t size, const char *tag);

#endif
