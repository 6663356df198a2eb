/* carm-query: evaluate a .carm model at console read-outs and print JSON.
 *
 *   carm-query MODEL.carm --alpha A --beta B --sid S   one JSON object
 *   carm-query MODEL.carm < lines                      one object per "alpha beta sid" line
 *
 * Exit status: 0 all answered; 1 a query could not be answered (the object carries its
 * status; stderr names the line); 2 bad arguments; 3 the model file cannot be read or is not
 * a valid model (stderr names the file, the status and the byte offset). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "carm/carm.h"

#define MAX_MODEL_BYTES (64u << 20)

static void usage(FILE *to) {
  fprintf(to,
          "usage: carm-query MODEL.carm [--alpha DEG --beta DEG --sid MM] | --version\n"
          "\n"
          "Evaluates the calibrated C-arm model MODEL.carm at a console read-out and prints\n"
          "one JSON object: K, R, t, P (world mm -> px), source_w, detector_centre_w, flags.\n"
          "  --alpha DEG  primary angle, degrees (LAO +)\n"
          "  --beta DEG   secondary angle, degrees (CRA +)\n"
          "  --sid MM     source-to-image distance as the console reports it, mm\n"
          "Without --alpha/--beta/--sid, reads lines \"alpha beta sid\" from stdin and prints\n"
          "one object per line (blank lines and lines starting with # are skipped).\n"
          "Exit status: 0 ok, 1 a query could not be answered, 2 bad arguments, 3 bad model.\n");
}

static int parse_double(const char *s, double *out) {
  char *end;
  errno = 0;
  *out = strtod(s, &end);
  /* ERANGE: overflow is refused; an underflow (1e-400) is a number, read as about 0 */
  return end != s && *end == '\0' && (errno != ERANGE || fabs(*out) < 1.0);
}

/* A JSON number, or null for a non-finite value (JSON has no NaN). */
static void put_num(double v) {
  if (isfinite(v))
    printf("%.17g", v);
  else
    printf("null");
}

static void put_vec(const double *v, int n) {
  int i;
  putchar('[');
  for (i = 0; i < n; ++i) {
    if (i) putchar(',');
    put_num(v[i]);
  }
  putchar(']');
}

static void put_query(double alpha, double beta, double sid) {
  printf("{\"alpha_deg\":");
  put_num(alpha);
  printf(",\"beta_deg\":");
  put_num(beta);
  printf(",\"sid_mm\":");
  put_num(sid);
}

static void print_pose(double alpha, double beta, double sid, carm_status s, const carm_pose *p) {
  int i, j;
  put_query(alpha, beta, sid);
  printf(",\"status\":\"%s\"", carm_status_name(s));
  if (s == CARM_OK) {
    double row[4];
    printf(",\"K\":[");
    for (i = 0; i < 3; ++i) {
      for (j = 0; j < 3; ++j) row[j] = p->K[i][j];
      if (i) putchar(',');
      put_vec(row, 3);
    }
    printf("],\"R\":[");
    for (i = 0; i < 3; ++i) {
      for (j = 0; j < 3; ++j) row[j] = p->R[i][j];
      if (i) putchar(',');
      put_vec(row, 3);
    }
    printf("],\"t\":");
    for (j = 0; j < 3; ++j) row[j] = p->t[j];
    put_vec(row, 3);
    printf(",\"P\":[");
    for (i = 0; i < 3; ++i) {
      for (j = 0; j < 4; ++j) row[j] = p->P[i][j];
      if (i) putchar(',');
      put_vec(row, 4);
    }
    printf("],\"source_w\":");
    for (j = 0; j < 3; ++j) row[j] = p->source_w[j];
    put_vec(row, 3);
    printf(",\"detector_centre_w\":");
    for (j = 0; j < 3; ++j) row[j] = p->detector_centre_w[j];
    put_vec(row, 3);
    printf(",\"flags\":[");
    j = 0;
    if (p->flags & CARM_FLAG_OUTSIDE_DOMAIN) printf("%s\"outside_domain\"", j++ ? "," : "");
    if (p->flags & CARM_FLAG_NOT_CALIBRATED_VIEW)
      printf("%s\"not_calibrated_view\"", j++ ? "," : "");
    putchar(']');
  }
  printf("}\n");
}

/* Reads the whole file; returns NULL (with a message) on failure. */
static unsigned char *read_file(const char *path, size_t *size) {
  FILE *f = fopen(path, "rb");
  unsigned char *buf = NULL;
  size_t cap = 0, len = 0;
  if (!f) {
    fprintf(stderr, "carm-query: cannot open model file %s: %s\n", path, strerror(errno));
    return NULL;
  }
  for (;;) {
    size_t got;
    if (len == cap) {
      unsigned char *grown;
      if (cap >= MAX_MODEL_BYTES) {
        fprintf(stderr, "carm-query: %s: larger than %u bytes, not a .carm model\n", path,
                MAX_MODEL_BYTES);
        free(buf);
        fclose(f);
        return NULL;
      }
      cap = cap ? 2 * cap : 65536;
      grown = (unsigned char *)realloc(buf, cap);
      if (!grown) {
        fprintf(stderr, "carm-query: out of memory reading %s\n", path);
        free(buf);
        fclose(f);
        return NULL;
      }
      buf = grown;
    }
    got = fread(buf + len, 1, cap - len, f);
    len += got;
    if (got == 0) break;
  }
  if (ferror(f)) {
    fprintf(stderr, "carm-query: error reading %s\n", path);
    free(buf);
    fclose(f);
    return NULL;
  }
  fclose(f);
  *size = len;
  return buf;
}

/* Splits a line into exactly three numbers. */
static int parse_line(char *line, double v[3]) {
  int n = 0;
  char *tok = strtok(line, " \t\r\n,");
  while (tok) {
    if (n == 3 || !parse_double(tok, &v[n])) return 0;
    ++n;
    tok = strtok(NULL, " \t\r\n,");
  }
  return n == 3;
}

/* Reads one line of stdin into buf without its '\n'; returns 0 at the end of input. The
   byte count, not strchr, decides: *too_long when the line did not fit (the rest is
   skipped), *has_nul when it holds a NUL byte. */
static int read_line(char *buf, size_t cap, int *too_long, int *has_nul) {
  size_t n = 0;
  int ch, any = 0;
  *too_long = *has_nul = 0;
  while ((ch = getchar()) != EOF) {
    any = 1;
    if (ch == '\n') break;
    if (ch == '\0') *has_nul = 1;
    if (n + 1 < cap)
      buf[n++] = (char)ch;
    else
      *too_long = 1;
  }
  buf[n] = '\0';
  return any;
}

int main(int argc, char **argv) {
  const char *model_path = NULL;
  double alpha = 0, beta = 0, sid = 0;
  int have = 0; /* bits: 1 alpha, 2 beta, 4 sid */
  int i, failures = 0;
  unsigned char *blob;
  size_t size = 0, bad = 0;
  static carm_model model;
  carm_status s;

  for (i = 1; i < argc; ++i) {
    const char *a = argv[i];
    if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
      usage(stdout);
      return 0;
    }
    if (strcmp(a, "--version") == 0) { /* the runtime linked, not only the header */
      printf("carm-query %s (carm runtime %s)\n", CARM_VERSION_STRING, carm_version_string());
      return 0;
    }
    if (strcmp(a, "--alpha") == 0 || strcmp(a, "--beta") == 0 || strcmp(a, "--sid") == 0) {
      const int bit = a[2] == 'a' ? 1 : a[2] == 'b' ? 2 : 4;
      double *dst = bit == 1 ? &alpha : bit == 2 ? &beta : &sid;
      if (i + 1 >= argc || !parse_double(argv[i + 1], dst)) {
        fprintf(stderr, "carm-query: %s needs a number%s%s\n", a, i + 1 < argc ? ", got " : "",
                i + 1 < argc ? argv[i + 1] : "");
        usage(stderr);
        return 2;
      }
      have |= bit;
      ++i;
    } else if (a[0] == '-' && a[1] != '\0') {
      fprintf(stderr, "carm-query: unknown option %s\n", a);
      usage(stderr);
      return 2;
    } else if (!model_path) {
      model_path = a;
    } else {
      fprintf(stderr, "carm-query: one model file only (got %s and %s)\n", model_path, a);
      usage(stderr);
      return 2;
    }
  }
  if (!model_path) {
    fprintf(stderr, "carm-query: no model file given\n");
    usage(stderr);
    return 2;
  }
  if (have != 0 && have != 7) {
    fprintf(stderr, "carm-query: give all of --alpha, --beta and --sid, or none (stdin mode)\n");
    usage(stderr);
    return 2;
  }

  blob = read_file(model_path, &size);
  if (!blob) return 3;
  s = carm_load(&model, blob, size, &bad);
  free(blob);
  if (s != CARM_OK) {
    fprintf(stderr, "carm-query: %s: not a valid .carm model: %s at byte offset %lu\n", model_path,
            carm_status_name(s), (unsigned long)bad);
    return 3;
  }

  if (have == 7) {
    carm_pose p;
    s = carm_eval(&model, alpha, beta, sid, &p);
    print_pose(alpha, beta, sid, s, &p);
    if (s != CARM_OK) {
      fprintf(stderr, "carm-query: cannot answer alpha %g beta %g sid %g: %s\n", alpha, beta, sid,
              carm_status_name(s));
      return 1;
    }
    return 0;
  }

  {
    char line[4096];
    long line_no = 0, first_bad = 0;
    int too_long, has_nul;
    while (read_line(line, sizeof line, &too_long, &has_nul)) {
      double v[3];
      const char *c = line;
      carm_pose p;
      ++line_no;
      while (*c == ' ' || *c == '\t') ++c;
      if (!has_nul && !too_long && (*c == '\0' || *c == '\r' || *c == '#')) continue;
      /* a NUL first: it would hide the rest of the line from the blank test and the parse */
      if (has_nul || too_long || !parse_line(line, v)) {
        printf("{\"line\":%ld,\"status\":\"%s\"}\n", line_no,
               !has_nul && too_long ? "line_too_long" : "parse_error");
        if (has_nul)
          fprintf(stderr, "carm-query: stdin line %ld: holds a NUL byte; give text lines "
                  "\"alpha beta sid\"\n", line_no);
        else if (too_long)
          fprintf(stderr, "carm-query: stdin line %ld: longer than %lu bytes\n", line_no,
                  (unsigned long)sizeof line - 1);
        else
          fprintf(stderr,
                  "carm-query: stdin line %ld: expected three numbers \"alpha beta sid\"\n",
                  line_no);
        if (!failures++) first_bad = line_no;
        continue;
      }
      s = carm_eval(&model, v[0], v[1], v[2], &p);
      print_pose(v[0], v[1], v[2], s, &p);
      if (s != CARM_OK) {
        fprintf(stderr, "carm-query: stdin line %ld: cannot answer: %s\n", line_no,
                carm_status_name(s));
        if (!failures++) first_bad = line_no;
      }
    }
    if (fflush(stdout) != 0) {
      fprintf(stderr, "carm-query: cannot write the output\n");
      return 1;
    }
    if (failures) {
      fprintf(stderr, "carm-query: %d line(s) could not be answered, the first is line %ld\n",
              failures, first_bad);
      return 1;
    }
  }
  return 0;
}
