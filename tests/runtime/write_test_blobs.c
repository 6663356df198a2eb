/* Writes test blobs into a directory: every golden blob (golden_<name>.carm, with
 * <name>.queries = "alpha beta sid" lines and <name>.expected = the golden status, flags
 * and P of each query), and one test-encoder blob per kind (tb_<kind>.carm). With --corpus
 * it also writes truncated and bit-flipped variants, to seed tests/runtime/corpus/.
 * Usage: write_test_blobs [--corpus] DIR */
#include <stdio.h>
#include <string.h>

#include "blob_builder.h"
#include "carm/carm.h"
#ifdef CARM_HAVE_GOLDEN
#include "golden/golden.h"
#endif

static int write_file(const char *dir, const char *name, const void *data, size_t n) {
  char path[1024], tmp[1040];
  FILE *f;
  snprintf(path, sizeof path, "%s/%s", dir, name);
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  f = fopen(tmp, "wb");
  if (!f || fwrite(data, 1, n, f) != n || fclose(f) != 0) {
    fprintf(stderr, "write_test_blobs: cannot write %s\n", tmp);
    return 1;
  }
  if (rename(tmp, path) != 0) {
    fprintf(stderr, "write_test_blobs: cannot rename %s to %s\n", tmp, path);
    return 1;
  }
  return 0;
}

static int write_variants(const char *dir, const char *stem, const uint8_t *blob, size_t n) {
  static uint8_t work[1 << 16];
  static const size_t cuts[4] = {0, 16, 31, 100};
  char name[256];
  size_t i;
  int err = 0;
  if (n > sizeof work) return 1;
  for (i = 0; i < 4; ++i) {
    const size_t len = cuts[i] < n ? cuts[i] : n / 2;
    snprintf(name, sizeof name, "%s_cut%lu.carm", stem, (unsigned long)len);
    err |= write_file(dir, name, blob, len);
  }
  snprintf(name, sizeof name, "%s_cut_last.carm", stem);
  err |= write_file(dir, name, blob, n - 1);
  /* flips with the CRC fixed, at a few places: header, first section, middle, end */
  for (i = 0; i < 6; ++i) {
    const size_t at = i == 0 ? 17 : i == 1 ? 28 : i == 2 ? 44 : i == 3 ? n / 2 : i == 4 ? n - 12 : n - 5;
    memcpy(work, blob, n);
    work[at] ^= (uint8_t)(0x81u >> i);
    tb_recrc(work, n);
    snprintf(name, sizeof name, "%s_flip%lu.carm", stem, (unsigned long)at);
    err |= write_file(dir, name, work, n);
  }
  return err;
}

int main(int argc, char **argv) {
  static const uint32_t kinds[5] = {CARM_KIND_M1, CARM_KIND_M2, CARM_KIND_M3, CARM_KIND_DUMAY,
                                    CARM_KIND_PER_VIEW};
  static const char *kind_names[5] = {"m1", "m2", "m3", "dumay", "per_view"};
  static uint8_t blob[TB_CAPACITY];
  static tb_model spec;
  const int corpus = argc == 3 && strcmp(argv[1], "--corpus") == 0;
  const char *dir = argv[argc - 1];
  char name[256];
  int err = 0, k;
  if (argc != 2 && !corpus) {
    fprintf(stderr, "usage: write_test_blobs [--corpus] DIR\n");
    return 2;
  }
  for (k = 0; k < 5; ++k) {
    size_t n;
    tb_default(&spec, kinds[k]);
    spec.with_meta = 1;
    if (kinds[k] == CARM_KIND_M3) spec.deg_u = spec.deg_v = 4;
    n = tb_write(&spec, blob, sizeof blob, NULL);
    snprintf(name, sizeof name, "tb_%s.carm", kind_names[k]);
    err |= write_file(dir, name, blob, n);
    snprintf(name, sizeof name, "tb_%s", kind_names[k]);
    if (corpus) err |= write_variants(dir, name, blob, n);
  }
  { /* a blob with one byte changed and the CRC left alone: carm-query must name the CRC */
    size_t n;
    tb_default(&spec, CARM_KIND_M1);
    n = tb_write(&spec, blob, sizeof blob, NULL);
    blob[40] ^= 0x10;
    err |= write_file(dir, "bad_crc.carm", blob, n);
  }
#ifdef CARM_HAVE_GOLDEN
  {
    size_t i, q;
    for (i = 0; i < golden_model_count; ++i) {
      const golden_model *g = &golden_models[i];
      snprintf(name, sizeof name, "golden_%s.carm", g->name);
      err |= write_file(dir, name, g->blob, g->blob_size);
      if (corpus) {
        snprintf(name, sizeof name, "golden_%s", g->name);
        err |= write_variants(dir, name, g->blob, g->blob_size);
        continue;
      }
      {
        static char text[1 << 20];
        size_t len = 0;
        for (q = 0; q < g->n_queries && len + 128 < sizeof text; ++q)
          len += (size_t)snprintf(text + len, sizeof text - len, "%.17g %.17g %.17g\n",
                                  g->queries[q].alpha_deg, g->queries[q].beta_deg,
                                  g->queries[q].sid_mm);
        snprintf(name, sizeof name, "%s.queries", g->name);
        err |= write_file(dir, name, text, len);
        len = 0;
        for (q = 0; q < g->n_queries && len + 600 < sizeof text; ++q) {
          const golden_query *gq = &g->queries[q];
          int j;
          len += (size_t)snprintf(text + len, sizeof text - len, "%d %u", gq->status, gq->flags);
          for (j = 0; j < 12; ++j)
            len += (size_t)snprintf(text + len, sizeof text - len, " %.17g", gq->P[j]);
          len += (size_t)snprintf(text + len, sizeof text - len, "\n");
        }
        snprintf(name, sizeof name, "%s.expected", g->name);
        err |= write_file(dir, name, text, len);
      }
    }
  }
#endif
  return err;
}
