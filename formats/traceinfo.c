/*
** traceinfo.c: print and validate a node-access trace.
**
**   traceinfo [--no-verify] [--units] [--threads N] FILE
**   traceinfo --dump FILE
**
** The summary prints the header and the footer as `key: value` lines, one
** fact a line, so that scripts can grep them.  Before printing, it decodes
** every chunk and checks it against the footer (fmt_tr_verify), so a
** flipped bit anywhere in the file is reported; --no-verify skips that for a
** quick look at a huge file.  --dump prints one read per line,
** `unit ray depth morton_hex`, in file order, ray being the unit-local ray
** index.
**
** Exit status: 0 on success, 1 when the file is bad (one line on stderr
** naming the file and the problem), 2 on a usage error.
*/
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmt.h"

/* An error line (fmt_cli_fail: one line, whatever the arguments hold),
** then `code`. */
#define die(code, ...) fmt_cli_fail((code), "traceinfo", __VA_ARGS__)

static const char *const ASSIGN[] = {"block", "interleave", "octant"};
static const char *const TRAVERSAL[] = {"ordered", "thesis", "restart", "shortstack"};
static const char *const PRECISION[] = {"float", "double", "fixed", "exact"};
static const char *const PROJECTION[] = {"perspective", "ortho"};

/* The synopsis; with `options`, what each option does (--help). */
static void usage(FILE *f, int options) {
  fputs("usage: traceinfo [--no-verify] [--units] [--threads N] FILE\n"
        "       traceinfo --dump FILE\n", f);
  if (!options) return;
  fputs("  FILE          a trace written by tracegen (formats/trace_container.md)\n"
        "  --no-verify   print the header and footer without decoding every chunk\n"
        "                first (by default a flipped bit anywhere is reported)\n"
        "  --units       reads and footprint per depth for each unit too\n"
        "  --threads N   threads that verify, 0 = one per CPU (default 0)\n"
        "  --dump        print every read instead, a line each: unit ray depth\n"
        "                morton_hex, ray being the unit's own ray index\n", f);
}

static int fail(const char *path, const fmt_error *e) {
  char buf[256];
  return die(1, "%s: %s", path, fmt_error_format(e, buf, sizeof buf));
}

static void print3(const char *key, const double v[3]) {
  printf("%s: %.17g,%.17g,%.17g\n", key, v[0], v[1], v[2]);
}

static void summary(const char *path, const fmt_trace_reader *r, int per_unit_levels, int verified) {
  const fmt_trace_header *h = fmt_tr_header(r);
  const fmt_unit_stats *t = fmt_tr_total_stats(r);
  printf("file: %s\n", path);
  printf("bytes: %" PRIu64 "\n", fmt_tr_file_size(r));
  printf("version: %u\n", (unsigned)h->version);
  printf("scene: %s\n", h->scene);
  printf("depth: %u\n", (unsigned)h->depth);
  printf("voxel_hash: %016" PRIx64 "\n", h->voxel_hash);
  printf("voxel_count: %" PRIu64 "\n", h->voxel_count);
  print3("root_origin", h->root_origin);
  printf("root_size: %.17g\n", h->root_size);
  printf("resolution: %ux%u\n", (unsigned)h->width, (unsigned)h->height);
  printf("tile: %u\n", (unsigned)h->tile);
  printf("units: %u\n", (unsigned)h->units);
  printf("assign: %s\n", ASSIGN[h->assign]);
  if (h->traversal == FMT_TRAV_SHORTSTACK)
    printf("traversal: shortstack:%u\n", (unsigned)h->traversal_param);
  else
    printf("traversal: %s\n", TRAVERSAL[h->traversal]);
  printf("precision: %s\n", PRECISION[h->precision]);
  printf("projection: %s\n", PROJECTION[h->projection]);
  print3("eye", h->eye);
  print3("target", h->target);
  print3("up", h->up);
  printf("fov: %.17g\n", h->fov);
  printf("creator: %s\n", h->creator);
  for (size_t i = 0; i < fmt_tr_meta_count(r); i++) {
    const char *k, *v;
    fmt_tr_meta(r, i, &k, &v);
    printf("meta.%s: %s\n", k, v);
  }
  printf("chunks: %zu\n", fmt_tr_chunk_count(r));
  printf("rays: %" PRIu64 "\n", t->rays);
  printf("hits: %" PRIu64 "\n", t->hits);
  printf("accesses: %" PRIu64 "\n", t->accesses);
  printf("accesses_per_ray: %.4f\n", t->rays ? (double)t->accesses / (double)t->rays : 0.0);
  printf("bytes_per_access: %.4f\n",
         t->accesses ? (double)fmt_tr_file_size(r) / (double)t->accesses : 0.0);
  for (unsigned d = 0; d < h->depth; d++) {
    printf("level.%u.accesses: %" PRIu64 "\n", d, t->level_accesses[d]);
    printf("level.%u.footprint: %" PRIu64 "\n", d, t->level_footprint[d]);
  }
  for (uint32_t u = 0; u < h->units; u++) {
    const fmt_unit_stats *s = fmt_tr_unit_stats(r, u);
    printf("unit.%u.rays: %" PRIu64 "\n", (unsigned)u, s->rays);
    printf("unit.%u.hits: %" PRIu64 "\n", (unsigned)u, s->hits);
    printf("unit.%u.accesses: %" PRIu64 "\n", (unsigned)u, s->accesses);
    for (unsigned d = 0; per_unit_levels && d < h->depth; d++) {
      printf("unit.%u.level.%u.accesses: %" PRIu64 "\n", (unsigned)u, d, s->level_accesses[d]);
      printf("unit.%u.level.%u.footprint: %" PRIu64 "\n", (unsigned)u, d, s->level_footprint[d]);
    }
  }
  printf("verified: %s\n", verified ? "yes" : "no");
}

static int dump(const char *path, fmt_trace_reader *r) {
  fmt_decoder *d = fmt_decoder_create();
  if (!d) {
    fmt_error e = {FMT_E_NOMEM, -1, -1, 0, ""};
    return fail(path, &e);
  }
  static char obuf[1 << 20];
  setvbuf(stdout, obuf, _IOFBF, sizeof obuf);
  for (size_t i = 0; i < fmt_tr_chunk_count(r); i++) {
    fmt_chunk c;
    fmt_error e;
    if (fmt_tr_decode(r, i, d, &c, &e)) {
      fflush(stdout);
      fmt_decoder_free(d);
      return fail(path, &e);
    }
    for (uint32_t k = 0; k < c.ray_count; k++)
      for (uint32_t j = c.ray_start[k]; j < c.ray_start[k + 1]; j++)
        printf("%u %" PRIu64 " %u %" PRIx64 "\n", (unsigned)c.unit, c.first_ray + k,
               fmt_morton_depth(c.codes[j]), c.codes[j]);
  }
  fmt_decoder_free(d);
  if (fflush(stdout)) {
    return die(1, "<stdout>: %s", strerror(errno));
  }
  return 0;
}

int main(int argc, char **argv) {
  int do_dump = 0, verify = 1, per_unit = 0;
  unsigned threads = 0;
  const char *path = NULL;
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    if (!strcmp(a, "--dump")) do_dump = 1;
    else if (!strcmp(a, "--no-verify")) verify = 0;
    else if (!strcmp(a, "--units")) per_unit = 1;
    else if (!strcmp(a, "--threads")) {
      char *end;
      if (i + 1 >= argc) return die(2, "--threads needs a value");
      errno = 0;
      unsigned long v = strtoul(argv[++i], &end, 10);
      if (*end || errno || v > 256 || argv[i][0] == '-') {
        return die(2, "--threads: '%s' is not a number in 0..256", argv[i]);
      }
      threads = (unsigned)v;
    } else if (!strcmp(a, "-h") || !strcmp(a, "--help")) { usage(stdout, 1); return 0; }
    else if (a[0] == '-' && a[1]) return die(2, "unknown option '%s' (see --help)", a);
    else if (path) return die(2, "more than one FILE ('%s')", a);
    else path = a;
  }
  if (argc < 2) { usage(stderr, 0); return 2; }
  if (!path) return die(2, "no FILE given (see --help)");

  fmt_trace_reader *r;
  fmt_error e;
  if (fmt_tr_open(path, &r, &e)) return fail(path, &e);
  int rc;
  if (do_dump) {
    rc = dump(path, r);
  } else if (verify && fmt_tr_verify(r, threads, &e)) {
    rc = fail(path, &e);
  } else {
    summary(path, r, per_unit, verify);
    rc = 0;
  }
  fmt_tr_free(r);
  return rc;
}
