/*
** bench_curve.c: speed of the stack-distance engine (cachesim's cs_sd)
** against the naive LRU stack, in the same run (a benchmark, not a test:
** it is not registered with ctest and asserts nothing about time).
**
**   bench_curve [DEPTH] [WxH] [NAIVE] [REPEATS]   default: 13 640x480 200000 3
**
** The stream is realistic: the synthetic sphere scene (synth.h) traced at
** W x H in 2x2 tiles on one unit, split by depth into one line stream per
** level (lines of one node), as cs_curves_trace feeds its engines.
**
**   1. cs_sd: one engine per level, the best of REPEATS passes over every
**      level; M accesses/s per level and over all levels, with no
**      footprint hint (growth from the smallest size is paid for) and with
**      the exact footprint as the hint (what cs_curves_trace does with the
**      trace footer's footprints).  Creation and freeing are timed too.
**   2. Baseline: the naive LRU stack (an array searched linearly from the
**      most recent end and moved to front) on the first NAIVE accesses of
**      each level, against cs_sd on the same prefixes.  The distances of
**      both must agree (a mismatch is fatal); the ratio of the two speeds
**      is printed.  The naive cost grows with the distances, so the ratio
**      grows with NAIVE and with the footprint.
** Stream generation is outside the timings.  Exit status 0, or 1 on a
** mismatch or a failure, 2 on a bad command line.
*/
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cs_internal.h"
#include "fmt.h"
#include "synth.h"

/* Accesses per cs_sd_access_n call in the batch column, as cs_curves_trace
** buffers them. */
#define BATCH 4096

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

typedef struct stream { uint64_t *a; size_t n, cap; uint64_t footprint; } stream;

static void push(stream *s, uint64_t v) {
  if (s->n == s->cap) {
    s->cap = s->cap ? 2 * s->cap : 4096;
    s->a = realloc(s->a, s->cap * sizeof *s->a);
    if (!s->a) exit(1);
  }
  s->a[s->n++] = v;
}

/* cs_sd over the first n reads of a stream; returns the sum of distances
** (cold counted as 0) plus the number of cold reads, as a checksum. */
static uint64_t run_sd(const uint64_t *a, size_t n, uint64_t hint, int batch,
                       uint64_t *footprint) {
  cs_sd *sd = cs_sd_create(hint);
  if (!sd) exit(1);
  uint64_t sum = 0, cold = 0;
  if (batch) {
    uint64_t dist[BATCH];
    for (size_t i = 0; i < n; i += BATCH) {
      size_t m = n - i < BATCH ? n - i : BATCH;
      cs_sd_access_n(sd, a + i, m, dist);
      for (size_t k = 0; k < m; k++) {
        if (dist[k] == CS_SD_COLD) cold++;
        else sum += dist[k];
      }
    }
  } else {
    for (size_t i = 0; i < n; i++) {
      uint64_t d = cs_sd_access(sd, a[i]);
      if (d == CS_SD_COLD) cold++;
      else sum += d;
    }
  }
  if (cs_sd_failed(sd)) {
    fprintf(stderr, "bench_curve: cs_sd ran out of memory\n");
    exit(1);
  }
  cs_sd_free(sd);
  if (footprint) *footprint = cold;
  return sum + cold;
}

/* The naive stack over the first n reads; the same checksum. */
static uint64_t run_naive(const uint64_t *a, size_t n) {
  uint64_t *st = malloc((n ? n : 1) * sizeof *st);
  if (!st) exit(1);
  size_t top = 0;                  /* st[0..top), most recent at top - 1 */
  uint64_t sum = 0, cold = 0;
  for (size_t i = 0; i < n; i++) {
    size_t p = top;
    while (p > 0 && st[p - 1] != a[i]) p--;
    if (p == 0) {
      cold++;
      st[top++] = a[i];
    } else {
      sum += top - p;
      memmove(st + p - 1, st + p, (top - p) * sizeof *st);
      st[top - 1] = a[i];
    }
  }
  free(st);
  return sum + cold;
}

static unsigned long arg(const char *s, const char *what, unsigned long lo, unsigned long hi) {
  char *end;
  unsigned long v = strtoul(s, &end, 10);
  if (end == s || *end || v < lo || v > hi || s[0] == '-') {
    fprintf(stderr, "bench_curve: %s '%s' is not a number in %lu..%lu\n", what, s, lo, hi);
    exit(2);
  }
  return v;
}

int main(int argc, char **argv) {
  unsigned depth = 13, w = 640, h = 480, reps = 3;
  size_t naive = 200000;
  if (argc > 5) {
    fprintf(stderr, "usage: bench_curve [DEPTH] [WxH] [NAIVE] [REPEATS]\n");
    return 2;
  }
  if (argc > 1) depth = (unsigned)arg(argv[1], "DEPTH", 1, 21);
  if (argc > 2 && (sscanf(argv[2], "%ux%u", &w, &h) != 2 || w < 1 || h < 1 || w > 16384 || h > 16384)) {
    fprintf(stderr, "bench_curve: WxH '%s' is not a resolution\n", argv[2]);
    return 2;
  }
  if (argc > 3) naive = arg(argv[3], "NAIVE", 0, 1ul << 40);
  if (argc > 4) reps = (unsigned)arg(argv[4], "REPEATS", 1, 100);

  /* The streams. */
  syn_scene *sc = syn_create(depth, w, h);
  if (!sc) return 1;
  stream lv[FMT_MORTON_MAX_DEPTH];
  memset(lv, 0, sizeof lv);
  size_t cap = 1024 + 64 * (size_t)depth;
  uint64_t *codes = malloc(cap * sizeof *codes);
  syn_tiles it;
  unsigned px, py;
  syn_tiles_init(&it, w, h, SYN_DEFAULT_TILE);
  while (syn_tiles_next(&it, &px, &py)) {
    size_t n = syn_ray(sc, px, py, codes, cap, NULL);
    if (n > cap) {
      cap = n;
      uint64_t *g = realloc(codes, cap * sizeof *codes);
      if (!g) { fprintf(stderr, "bench_curve: out of memory\n"); exit(1); }
      codes = g;
      n = syn_ray(sc, px, py, codes, cap, NULL);
    }
    for (size_t i = 0; i < n; i++) push(&lv[fmt_morton_depth(codes[i])], codes[i]);
  }
  free(codes);
  syn_free(sc);

  /* 1. */
  printf("# cs_sd: synthetic sphere, depth %u, %ux%u, 2x2 tiles, 1 unit, best of %u\n\n"
         "M accesses/s of cs_sd per level:\n\n", depth, w, h, reps);
  printf("| depth | accesses | footprint | no hint | exact hint | exact hint, batch |\n"
         "|---:|---:|---:|---:|---:|---:|\n");
  uint64_t total = 0;
  for (unsigned d = 0; d < depth; d++) {
    run_sd(lv[d].a, lv[d].n, 0, 0, &lv[d].footprint);
    total += lv[d].n;
  }
  double all_best[3] = {1e300, 1e300, 1e300};
  for (int mode = 0; mode < 3; mode++)
    for (unsigned r = 0; r < reps; r++) {
      double t0 = now();
      for (unsigned d = 0; d < depth; d++)
        run_sd(lv[d].a, lv[d].n, mode ? lv[d].footprint : 0, mode == 2, NULL);
      double t = now() - t0;
      if (t < all_best[mode]) all_best[mode] = t;
    }
  for (unsigned d = 0; d < depth; d++) {
    double best[3] = {1e300, 1e300, 1e300};
    for (int mode = 0; mode < 3; mode++)
      for (unsigned r = 0; r < reps; r++) {
        double t0 = now();
        run_sd(lv[d].a, lv[d].n, mode ? lv[d].footprint : 0, mode == 2, NULL);
        double t = now() - t0;
        if (t < best[mode]) best[mode] = t;
      }
    printf("| %u | %zu | %llu | %.1f | %.1f | %.1f |\n", d, lv[d].n,
           (unsigned long long)lv[d].footprint, (double)lv[d].n / best[0] / 1e6,
           (double)lv[d].n / best[1] / 1e6, (double)lv[d].n / best[2] / 1e6);
  }
  printf("| all | %llu | | %.1f | %.1f | %.1f |\n\n", (unsigned long long)total,
         (double)total / all_best[0] / 1e6, (double)total / all_best[1] / 1e6,
         (double)total / all_best[2] / 1e6);

  /* 2. */
  if (naive == 0) return 0;
  double t_sd = 1e300, t_nv = 1e300;
  uint64_t n_pre = 0, c_sd = 0, c_nv = 0;
  for (unsigned d = 0; d < depth; d++) n_pre += lv[d].n < naive ? lv[d].n : naive;
  for (unsigned r = 0; r < reps; r++) {
    double t0 = now();
    c_sd = 0;
    for (unsigned d = 0; d < depth; d++) c_sd += run_sd(lv[d].a, lv[d].n < naive ? lv[d].n : naive, 0, 0, NULL);
    double t1 = now();
    c_nv = 0;
    for (unsigned d = 0; d < depth; d++) c_nv += run_naive(lv[d].a, lv[d].n < naive ? lv[d].n : naive);
    double t2 = now();
    if (t1 - t0 < t_sd) t_sd = t1 - t0;
    if (t2 - t1 < t_nv) t_nv = t2 - t1;
  }
  if (c_sd != c_nv) {
    fprintf(stderr, "bench_curve: cs_sd and the naive stack disagree (%llu != %llu)\n",
            (unsigned long long)c_sd, (unsigned long long)c_nv);
    return 1;
  }
  printf("first %zu accesses of each level (%llu in all):\n", naive, (unsigned long long)n_pre);
  printf("| engine | M accesses/s | ratio |\n|---|---:|---:|\n");
  printf("| naive stack | %.2f | 1.00 |\n", (double)n_pre / t_nv / 1e6);
  printf("| cs_sd | %.2f | %.1f |\n", (double)n_pre / t_sd / 1e6, t_nv / t_sd);
  for (unsigned d = 0; d < FMT_MORTON_MAX_DEPTH; d++) free(lv[d].a);
  return 0;
}
