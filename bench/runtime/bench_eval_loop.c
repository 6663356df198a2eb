/* The C baseline of the Python batch bench (bench/python/bench_eval.py): the same read-outs,
 * evaluated by a C loop over carm_eval and by carm_eval_batch, each writing the outputs the
 * Python call returns (K, R, t, P, source, detector centre, flags, status) into arrays.
 *   carm_bench_eval_loop MODEL.carm READOUTS.f64 [REPS]
 * READOUTS.f64: native doubles alpha, beta, sid per read-out. Prints the best of REPS
 * (default 5) in ns per read-out (the loop also into freshly allocated arrays, as Python's
 * call writes), and the sum of all P entries (to check that Python
 * evaluated the same read-outs). Exit 1 on any failure. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "carm/carm.h"
#include "carm/carm_batch.h"

static double now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static unsigned char *read_all(const char *path, size_t *size) {
  FILE *f = fopen(path, "rb");
  unsigned char *buf = NULL;
  long n = -1;
  if (f && fseek(f, 0, SEEK_END) == 0 && (n = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0 &&
      (buf = (unsigned char *)malloc((size_t)n + 1)) != NULL &&
      fread(buf, 1, (size_t)n, f) == (size_t)n) {
    fclose(f);
    *size = (size_t)n;
    return buf;
  }
  fprintf(stderr, "carm_bench_eval_loop: cannot read %s\n", path);
  free(buf);
  if (f) fclose(f);
  return NULL;
}

/* The plain loop an integrator would write; returns 1 if a read-out was not answered. */
static int eval_loop(const carm_model *m, size_t n, const double *alpha, const double *beta,
                     const double *sid, const carm_batch_out *out) {
  size_t i;
  int failed = 0;
  for (i = 0; i < n; ++i) {
    carm_pose p;
    const carm_status s = carm_eval(m, alpha[i], beta[i], sid[i], &p);
    if (s != CARM_OK) memset(&p, 0, sizeof p);
    memcpy(out->K[i], p.K, sizeof p.K);
    memcpy(out->R[i], p.R, sizeof p.R);
    memcpy(out->t[i], p.t, sizeof p.t);
    memcpy(out->P[i], p.P, sizeof p.P);
    memcpy(out->source_w[i], p.source_w, sizeof p.source_w);
    memcpy(out->detector_centre_w[i], p.detector_centre_w, sizeof p.detector_centre_w);
    out->flags[i] = p.flags;
    out->status[i] = s;
    failed |= s != CARM_OK;
  }
  return failed;
}

/* Output arrays for n read-outs (malloc'd: their pages are not touched yet). */
static void alloc_out(carm_batch_out *out, size_t n) {
  out->K = (double(*)[3][3])malloc(n * sizeof *out->K);
  out->R = (double(*)[3][3])malloc(n * sizeof *out->R);
  out->t = (double(*)[3])malloc(n * sizeof *out->t);
  out->P = (double(*)[3][4])malloc(n * sizeof *out->P);
  out->source_w = (double(*)[3])malloc(n * sizeof *out->source_w);
  out->detector_centre_w = (double(*)[3])malloc(n * sizeof *out->detector_centre_w);
  out->flags = (uint32_t *)malloc(n * sizeof *out->flags);
  out->status = (carm_status *)malloc(n * sizeof *out->status);
}

static void free_out(carm_batch_out *out) {
  free(out->K);
  free(out->R);
  free(out->t);
  free(out->P);
  free(out->source_w);
  free(out->detector_centre_w);
  free(out->flags);
  free(out->status);
}

int main(int argc, char **argv) {
  static carm_model model;
  unsigned char *blob, *raw;
  size_t blob_size, raw_size, n, i, bad = 0;
  double *alpha, *beta, *sid, best_loop = 1e300, best_batch = 1e300, best_fresh = 1e300, sum = 0;
  carm_batch_out out, fresh;
  int reps = argc > 3 ? atoi(argv[3]) : 5, r, failed = 0;
  if (argc < 3 || reps < 1) {
    fprintf(stderr, "usage: carm_bench_eval_loop MODEL.carm READOUTS.f64 [REPS]\n");
    return 2;
  }
  if (!(blob = read_all(argv[1], &blob_size)) || !(raw = read_all(argv[2], &raw_size))) return 1;
  if (carm_load(&model, blob, blob_size, &bad) != CARM_OK) {
    fprintf(stderr, "carm_bench_eval_loop: %s is not a valid model\n", argv[1]);
    return 1;
  }
  n = raw_size / (3 * sizeof(double));
  alpha = (double *)malloc(n * sizeof(double));
  beta = (double *)malloc(n * sizeof(double));
  sid = (double *)malloc(n * sizeof(double));
  alloc_out(&out, n);
  for (i = 0; i < n; ++i) { /* interleaved triples -> three arrays */
    memcpy(&alpha[i], raw + (3 * i) * sizeof(double), sizeof(double));
    memcpy(&beta[i], raw + (3 * i + 1) * sizeof(double), sizeof(double));
    memcpy(&sid[i], raw + (3 * i + 2) * sizeof(double), sizeof(double));
  }
  for (r = 0; r < reps; ++r) {
    double t0 = now_ns(), t1;
    failed |= eval_loop(&model, n, alpha, beta, sid, &out);
    t1 = now_ns();
    if ((t1 - t0) / (double)n < best_loop) best_loop = (t1 - t0) / (double)n;
    t0 = now_ns();
    failed |= carm_eval_batch(&model, n, alpha, beta, sid, &out) != CARM_OK;
    t1 = now_ns();
    if ((t1 - t0) / (double)n < best_batch) best_batch = (t1 - t0) / (double)n;
    /* as the Python call does: into new arrays, whose pages fault in as they are written */
    t0 = now_ns();
    alloc_out(&fresh, n);
    failed |= eval_loop(&model, n, alpha, beta, sid, &fresh);
    t1 = now_ns();
    free_out(&fresh);
    if ((t1 - t0) / (double)n < best_fresh) best_fresh = (t1 - t0) / (double)n;
  }
  for (i = 0; i < n; ++i)
    for (r = 0; r < 12; ++r) sum += out.P[i][r / 4][r % 4];
  printf("read-outs %lu\n", (unsigned long)n);
  printf("c_loop_ns_per_readout %.2f\n", best_loop);
  printf("c_batch_ns_per_readout %.2f\n", best_batch);
  printf("c_loop_fresh_ns_per_readout %.2f\n", best_fresh);
  printf("sum_P %.17g\n", sum);
  if (failed) fprintf(stderr, "carm_bench_eval_loop: some read-outs were not answered\n");
  return failed;
}
