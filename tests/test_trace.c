/*
** test_trace.c: round-trip property tests of the trace codec.
**
** Each case builds a random trace in memory (a list of rays per unit), writes
** it with the public writer, reads it back with the public reader, and
** checks that every code, ray boundary, count and footprint comes back.  The
** expected footprints come from a naive reference (sort and count unique per
** depth), independent of the codec's hash set.
**
** The random rays are walks with the structure of an octree traversal
** (descend, return to an ancestor's other child, re-read) mixed with
** hostile cases: jumps to unrelated nodes, skipped levels, repeated roots,
** empty rays, depth 21 codes, one-read rays, many units, tiny chunks.
**
** Also checked: the file bytes do not depend on how the units' calls
** interleave across threads, also with 500 units under a limit of 64 open
** files; fmt_tw_empty() writes what as many calls of
** fmt_tw_ray() for empty rays write; the writer rejects invalid codes; a
** writer freed without close leaves nothing behind.
*/
#include <dirent.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fmt.h"
#include "t.h"

typedef struct ray { uint64_t *c; size_t n; int hit; } ray;
typedef struct unit_rays { ray *r; size_t n; } unit_rays;

/* A random valid code at depth d. */
static uint64_t rand_code(unsigned d) {
  uint64_t low = d ? t_rand64() & ((d == 21) ? ~0ull >> 1 : ((1ull << (3 * d)) - 1)) : 0;
  return (1ull << (3 * d)) | low;
}

/* One ray: a walk over depths < D with the moves of a traversal and, with
** small probability, a jump, a root re-read or a skipped level. */
static ray make_ray(unsigned D, const ray *prev) {
  ray r = {0};
  size_t n = t_randn(8) == 0 ? 0 : 1 + t_randn(6 * D);
  r.c = malloc((n ? n : 1) * sizeof *r.c);
  uint64_t cur = 1;
  size_t start = 0;
  if (prev && prev->n && t_randn(3)) { /* share a prefix with the previous ray */
    start = t_randn(prev->n + 1);
    if (start > n) start = n;
    memcpy(r.c, prev->c, start * sizeof *r.c);
    if (start) cur = r.c[start - 1];
  }
  for (size_t i = start; i < n; i++) {
    unsigned d = fmt_morton_depth(cur);
    unsigned m = (unsigned)t_randn(100);
    if (i == 0 || m < 3) cur = 1;                                  /* root */
    else if (m < 6) cur = rand_code((unsigned)t_randn(D));         /* jump */
    else if (m < 8 && d + 2 < D) cur = fmt_morton_child(fmt_morton_child(cur, (unsigned)t_randn(8)), (unsigned)t_randn(8)); /* skip */
    else if (m < 60 && d + 1 < D) cur = fmt_morton_child(cur, (unsigned)t_randn(8)); /* descend */
    else if (d > 0) { unsigned k = 1 + (unsigned)t_randn(d); cur = fmt_morton_child(cur >> (3 * k), (unsigned)t_randn(8)); } /* up k, child */
    else cur = 1;
    r.c[i] = cur;
  }
  r.n = n;
  r.hit = (int)t_randn(2);
  return r;
}

static int cmp_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return x < y ? -1 : x > y;
}

/* Naive footprint: copy all codes, sort, count distinct per depth. */
static void naive_footprint(const unit_rays *u, size_t nu, unsigned D, uint64_t *fp) {
  size_t total = 0;
  for (size_t i = 0; i < nu; i++)
    for (size_t j = 0; j < u[i].n; j++) total += u[i].r[j].n;
  uint64_t *all = malloc((total ? total : 1) * sizeof *all);
  size_t k = 0;
  for (size_t i = 0; i < nu; i++)
    for (size_t j = 0; j < u[i].n; j++)
      for (size_t q = 0; q < u[i].r[j].n; q++) all[k++] = u[i].r[j].c[q];
  qsort(all, total, sizeof *all, cmp_u64);
  memset(fp, 0, D * sizeof *fp);
  for (size_t i = 0; i < total; i++)
    if (i == 0 || all[i] != all[i - 1]) fp[fmt_morton_depth(all[i])]++;
  free(all);
}

static char tmpdir[256];

static void path_in_tmp(char *buf, size_t n, const char *name) {
  snprintf(buf, n, "%s/%s", tmpdir, name);
}

typedef struct feed { fmt_trace_writer *w; unit_rays *u; uint32_t first, step, K; } feed;

/* Feed units first, first+step, ... ray by ray, round-robin. */
static void *feed_units(void *arg) {
  feed *f = arg;
  for (size_t j = 0;; j++) {
    int any = 0;
    for (uint32_t i = f->first; i < f->K; i += f->step) {
      if (j < f->u[i].n) {
        any = 1;
        if (fmt_tw_ray(f->w, i, f->u[i].r[j].c, f->u[i].r[j].n, f->u[i].r[j].hit)) abort();
      }
    }
    if (!any) break;
  }
  return NULL;
}

static int read_file(const char *p, uint8_t **buf, size_t *n) {
  FILE *f = fopen(p, "rb");
  if (!f) return 0;
  fseek(f, 0, SEEK_END);
  *n = (size_t)ftell(f);
  fseek(f, 0, SEEK_SET);
  *buf = malloc(*n ? *n : 1);
  size_t got = fread(*buf, 1, *n, f);
  fclose(f);
  return got == *n;
}

/* One round trip.
**   1. Make K units of random rays.
**   2. Write them (threads > 1: from several threads at once).
**   3. Open, check header, footer stats against the data and the naive
**      footprints; decode every chunk and compare with the rays.
**   4. Verify, and decode_all on 2 threads, comparing the access sum. */
static void round_trip(unsigned D, uint32_t K, size_t rays_per_unit, const fmt_write_opts *o,
                       int threads, const char *name, uint8_t **bytes_out, size_t *len_out) {
  /* 1. */
  unit_rays *u = calloc(K, sizeof *u);
  for (uint32_t i = 0; i < K; i++) {
    u[i].n = rays_per_unit ? t_randn(rays_per_unit + 1) : 0;
    u[i].r = calloc(u[i].n ? u[i].n : 1, sizeof *u[i].r);
    for (size_t j = 0; j < u[i].n; j++) u[i].r[j] = make_ray(D, j ? &u[i].r[j - 1] : NULL);
  }

  /* 2. */
  fmt_trace_header h;
  fmt_trace_header_init(&h);
  h.depth = D;
  h.units = K;
  h.width = 64;
  h.height = 48;
  h.tile = 2;
  h.voxel_hash = 0x0123456789abcdefull;
  snprintf(h.scene, sizeof h.scene, "random-d%u-k%u", D, (unsigned)K);
  snprintf(h.creator, sizeof h.creator, "test_trace");
  char path[300];
  path_in_tmp(path, sizeof path, name);
  fmt_trace_writer *w;
  fmt_error e;
  if (!T_EQ_INT(fmt_tw_create(path, &h, o, &w, &e), FMT_OK)) return;
  T_EQ_INT(fmt_tw_meta(w, "source", "test"), FMT_OK);
  if (threads > 1) {
    pthread_t t[8];
    feed f[8];
    for (int i = 0; i < threads; i++) {
      f[i] = (feed){w, u, (uint32_t)i, (uint32_t)threads, K};
      pthread_create(&t[i], NULL, feed_units, &f[i]);
    }
    for (int i = 0; i < threads; i++) pthread_join(t[i], NULL);
  } else {
    feed f = {w, u, 0, 1, K};
    feed_units(&f);
  }
  T_EQ_INT(fmt_tw_close(w, &e), FMT_OK);
  fmt_tw_free(w);

  /* 3. */
  fmt_trace_reader *r;
  if (!T_EQ_INT(fmt_tr_open(path, &r, &e), FMT_OK)) return;
  const fmt_trace_header *rh = fmt_tr_header(r);
  T_EQ_U64(rh->depth, D);
  T_EQ_U64(rh->units, K);
  T_EQ_U64(rh->voxel_hash, h.voxel_hash);
  T_CHECK(!strcmp(rh->scene, h.scene));
  T_EQ_U64(fmt_tr_meta_count(r), 1);
  uint64_t fp[FMT_MORTON_MAX_DEPTH], fp_all[FMT_MORTON_MAX_DEPTH];
  fmt_decoder *d = fmt_decoder_create();
  uint64_t total_acc = 0;
  int codes_ok = 1;
  for (uint32_t i = 0; i < K; i++) {
    const fmt_unit_stats *s = fmt_tr_unit_stats(r, i);
    uint64_t acc = 0, hits = 0;
    for (size_t j = 0; j < u[i].n; j++) { acc += u[i].r[j].n; hits += (uint64_t)u[i].r[j].hit; }
    T_EQ_U64(s->rays, u[i].n);
    T_EQ_U64(s->accesses, acc);
    T_EQ_U64(s->hits, hits);
    total_acc += acc;
    naive_footprint(&u[i], 1, D, fp);
    for (unsigned dd = 0; dd < D; dd++) T_EQ_U64(s->level_footprint[dd], fp[dd]);
    size_t first, count, j = 0;
    fmt_tr_unit_chunks(r, i, &first, &count);
    for (size_t ci = first; ci < first + count; ci++) {
      fmt_chunk c;
      if (!T_EQ_INT(fmt_tr_decode(r, ci, d, &c, &e), FMT_OK)) { codes_ok = 0; break; }
      T_EQ_U64(c.unit, i);
      T_EQ_U64(c.first_ray, j);
      for (uint32_t k = 0; k < c.ray_count; k++, j++) {
        const ray *want = &u[i].r[j];
        size_t n = c.ray_start[k + 1] - c.ray_start[k];
        if (n != want->n || memcmp(c.codes + c.ray_start[k], want->c, n * sizeof *want->c)) codes_ok = 0;
      }
    }
    T_EQ_U64(j, u[i].n);
  }
  T_CHECK(codes_ok);
  naive_footprint(u, K, D, fp_all);
  for (unsigned dd = 0; dd < D; dd++) T_EQ_U64(fmt_tr_total_stats(r)->level_footprint[dd], fp_all[dd]);
  T_EQ_U64(fmt_tr_total_stats(r)->accesses, total_acc);

  /* 4. */
  T_EQ_INT(fmt_tr_verify(r, 2, &e), FMT_OK);
  fmt_decoder_free(d);
  fmt_tr_free(r);
  if (bytes_out) T_CHECK(read_file(path, bytes_out, len_out));
  unlink(path);
  for (uint32_t i = 0; i < K; i++) {
    for (size_t j = 0; j < u[i].n; j++) free(u[i].r[j].c);
    free(u[i].r);
  }
  free(u);
}

static void test_round_trips(void) {
  fmt_write_opts o;
  for (int iter = 0; iter < 40; iter++) {
    fmt_write_opts_default(&o);
    unsigned D = 1 + (unsigned)t_randn(21);
    if (iter % 5 == 0) D = 21;
    uint32_t K = iter % 4 == 0 ? 1 + (uint32_t)t_randn(40) : 1 + (uint32_t)t_randn(3);
    o.ray_prefix = (int)t_randn(2);
    o.codec = t_randn(3) ? FMT_CODEC_ZSTD : FMT_CODEC_RAW;
    o.zstd_level = 1 + (int)t_randn(9);
    o.chunk_accesses = t_randn(2) ? 1 + (uint32_t)t_randn(300) : 1u << 20;
    round_trip(D, K, 200, &o, 1, "rt.trace", NULL, NULL);
  }
  /* No rays at all, and units with no rays. */
  fmt_write_opts_default(&o);
  round_trip(10, 3, 0, &o, 1, "empty.trace", NULL, NULL);
}

/* The same per-unit call sequences, fed on 1 and on 4 threads, give the
** same bytes. */
static void test_thread_determinism(void) {
  fmt_write_opts o;
  fmt_write_opts_default(&o);
  o.chunk_accesses = 500;
  uint64_t state = t_state_;
  uint8_t *a = NULL, *b = NULL;
  size_t na = 0, nb = 0;
  round_trip(12, 16, 300, &o, 1, "det1.trace", &a, &na);
  t_state_ = state; /* same random rays */
  round_trip(12, 16, 300, &o, 4, "det4.trace", &b, &nb);
  T_CHECK(a && b && na == nb && !memcmp(a, b, na));
  free(a);
  free(b);
}

/* Many units under a small limit of open files: the writer's spool is one
** file, not one per unit (with a file per unit, creating this writer failed
** at the 61st unit).  Units' chunks closed from 4 threads at once land in
** the spool interleaved; the bytes are still those of one thread. */
static void test_many_units_few_files(void) {
  struct rlimit old;
  if (getrlimit(RLIMIT_NOFILE, &old) || old.rlim_cur < 64) return;
  struct rlimit low = old;
  low.rlim_cur = 64;
  if (!T_CHECK(setrlimit(RLIMIT_NOFILE, &low) == 0)) return;
  fmt_write_opts o;
  fmt_write_opts_default(&o);
  o.chunk_accesses = 40; /* several chunks per unit */
  uint64_t state = t_state_;
  uint8_t *a = NULL, *b = NULL;
  size_t na = 0, nb = 0;
  round_trip(9, 500, 30, &o, 1, "many1.trace", &a, &na);
  t_state_ = state;
  round_trip(9, 500, 30, &o, 4, "many4.trace", &b, &nb);
  T_CHECK(a && b && na == nb && !memcmp(a, b, na));
  free(a);
  free(b);
  T_CHECK(setrlimit(RLIMIT_NOFILE, &old) == 0);
}

/* A ray repeated `times` times: long runs of empty rays without a ray
** struct each. */
typedef struct seg { ray r; uint64_t times; } seg;

/* Write the segments of unit u (u = 0..K-1, segs[u], nseg[u]) to path,
** empty rays through fmt_tw_ray one at a time (batch = 0) or gathered into
** fmt_tw_empty() calls, each run cut into a few calls at random points
** (some of 0 rays); the trace must verify. */
static void write_segs(const char *path, unsigned D, uint32_t K, seg **segs, const size_t *nseg,
                       const fmt_write_opts *o, int batch) {
  fmt_trace_header h;
  fmt_trace_header_init(&h);
  h.depth = D;
  h.units = K;
  fmt_trace_writer *w;
  fmt_error e;
  if (!T_EQ_INT(fmt_tw_create(path, &h, o, &w, &e), FMT_OK)) return;
  int ok = 1;
  for (uint32_t u = 0; u < K; u++) {
    uint64_t run = 0;
    for (size_t i = 0; i <= nseg[u]; i++) {
      const seg *s = i < nseg[u] ? &segs[u][i] : NULL;
      if (batch && s && !s->r.n && !s->r.hit) { run += s->times; continue; }
      while (run) {
        uint64_t k = t_randn(3) ? 1 + t_randn(run) : 0;
        ok &= fmt_tw_empty(w, u, k) == FMT_OK;
        run -= k;
      }
      for (uint64_t k = 0; s && k < s->times; k++)
        ok &= fmt_tw_ray(w, u, s->r.c, s->r.n, s->r.hit) == FMT_OK;
    }
  }
  T_CHECK(ok);
  T_EQ_INT(fmt_tw_close(w, &e), FMT_OK);
  fmt_tw_free(w);
  fmt_trace_reader *r;
  if (T_EQ_INT(fmt_tr_open(path, &r, &e), FMT_OK)) {
    T_EQ_INT(fmt_tr_verify(r, 1, &e), FMT_OK);
    for (uint32_t u = 0; u < K; u++) {
      uint64_t rays = 0;
      for (size_t i = 0; i < nseg[u]; i++) rays += segs[u][i].times;
      T_EQ_U64(fmt_tr_unit_stats(r, u)->rays, rays);
    }
    fmt_tr_free(r);
  }
}

/* fmt_tw_empty() against one fmt_tw_ray() per empty ray: the same bytes, in
** both record modes and both codecs, for runs of empty rays between random
** ones, runs that follow a chunk closed by its reads (small chunk_accesses),
** and one run that crosses the FMT_CHUNK_MAX_RAYS boundary. */
static void test_empty_runs(void) {
  const unsigned D = 9;
  const uint32_t K = 3;
  for (int iter = 0; iter < 4; iter++) {
    fmt_write_opts o;
    fmt_write_opts_default(&o);
    o.ray_prefix = iter & 1;
    o.codec = iter & 2 ? FMT_CODEC_RAW : FMT_CODEC_ZSTD;
    o.chunk_accesses = 1 + (uint32_t)t_randn(400);
    seg *segs[3];
    size_t nseg[3];
    for (uint32_t u = 0; u < K; u++) {
      nseg[u] = 200;
      segs[u] = calloc(nseg[u], sizeof *segs[u]);
      const ray *prev = NULL;
      for (size_t i = 0; i < nseg[u]; i++) {
        seg *s = &segs[u][i];
        if (t_randn(2)) {
          s->r = make_ray(D, prev);
          s->times = 1;
          prev = &s->r;
        } else {
          s->r.c = malloc(sizeof *s->r.c);
          s->times = 1 + t_randn(t_randn(4) ? 40 : 3000);
        }
      }
      if (u == 1) segs[u][nseg[u] / 2].times = 0; /* an empty segment */
    }
    /* Unit 2: a run past a chunk's ray limit, after a few rays. */
    segs[2][5].r.n = 0;
    segs[2][5].r.hit = 0;
    segs[2][5].times = FMT_CHUNK_MAX_RAYS + 1000;
    char pa[300], pb[300];
    path_in_tmp(pa, sizeof pa, "empty_one.trace");
    path_in_tmp(pb, sizeof pb, "empty_runs.trace");
    write_segs(pa, D, K, segs, nseg, &o, 0);
    write_segs(pb, D, K, segs, nseg, &o, 1);
    uint8_t *a = NULL, *b = NULL;
    size_t na = 0, nb = 0;
    T_CHECK(read_file(pa, &a, &na) && read_file(pb, &b, &nb) && na == nb && !memcmp(a, b, na));
    free(a);
    free(b);
    unlink(pa);
    unlink(pb);
    for (uint32_t u = 0; u < K; u++) {
      for (size_t i = 0; i < nseg[u]; i++) free(segs[u][i].r.c);
      free(segs[u]);
    }
  }
}

static size_t count_dir(const char *dir) {
  DIR *d = opendir(dir);
  size_t n = 0;
  struct dirent *de;
  while (d && (de = readdir(d)))
    if (strcmp(de->d_name, ".") && strcmp(de->d_name, "..")) n++;
  if (d) closedir(d);
  return n;
}

static void test_writer_errors(void) {
  fmt_trace_header h;
  fmt_trace_header_init(&h);
  h.depth = 4;
  char path[300];
  path_in_tmp(path, sizeof path, "bad.trace");
  fmt_trace_writer *w;
  fmt_error e;
  T_EQ_INT(fmt_tw_create(path, &h, NULL, &w, &e), FMT_OK);
  uint64_t deep[] = {1, 8, 64, 512, 4096}; /* 4096 has depth 4 = D: not a node */
  T_EQ_INT(fmt_tw_ray(w, 0, deep, 5, 1), FMT_E_ARG);
  uint64_t bad[] = {1, 2}; /* 2 is not a Morton code */
  T_EQ_INT(fmt_tw_ray(w, 0, bad, 2, 0), FMT_E_ARG);
  T_EQ_INT(fmt_tw_ray(w, 1, deep, 1, 0), FMT_E_ARG); /* unit 1 of 1 */
  T_EQ_INT(fmt_tw_empty(w, 1, 5), FMT_E_ARG);
  T_EQ_INT(fmt_tw_empty(NULL, 0, 5), FMT_E_STATE);
  T_EQ_INT(fmt_tw_ray(w, 0, deep, 4, 1), FMT_OK);
  T_EQ_INT(fmt_tw_meta(w, "bad key", "x"), FMT_E_ARG);
  fmt_tw_free(w); /* never closed: nothing may remain */
  T_EQ_U64(count_dir(tmpdir), 0);
  fmt_tw_free(NULL);                     /* every free accepts NULL */
  fmt_tr_free(NULL);
  fmt_decoder_free(NULL);

  /* A refused ray leaves no trace in the counts: verify recounts them. */
  T_EQ_INT(fmt_tw_create(path, &h, NULL, &w, &e), FMT_OK);
  uint64_t late_bad[] = {1, 8, 64, 2}; /* valid, valid, valid, invalid */
  T_EQ_INT(fmt_tw_ray(w, 0, late_bad, 4, 0), FMT_E_ARG);
  T_EQ_INT(fmt_tw_ray(w, 0, deep, 4, 1), FMT_OK);
  T_EQ_INT(fmt_tw_empty(w, 0, 0), FMT_OK);
  T_EQ_INT(fmt_tw_close(w, &e), FMT_OK);
  T_EQ_INT(fmt_tw_empty(w, 0, 1), FMT_E_STATE);
  fmt_tw_free(w);
  fmt_trace_reader *r;
  if (T_EQ_INT(fmt_tr_open(path, &r, &e), FMT_OK)) {
    T_EQ_INT(fmt_tr_verify(r, 1, &e), FMT_OK);
    T_EQ_U64(fmt_tr_total_stats(r)->level_accesses[0], 1);
    T_EQ_U64(fmt_tr_total_stats(r)->accesses, 4);
    fmt_tr_free(r);
  }
  unlink(path);

  h.depth = 22;
  T_EQ_INT(fmt_tw_create(path, &h, NULL, &w, &e), FMT_E_ARG);
  h.depth = 4;
  h.units = 0;
  T_EQ_INT(fmt_tw_create(path, &h, NULL, &w, &e), FMT_E_ARG);
  h.units = 1;
  fmt_write_opts o;
  fmt_write_opts_default(&o);
  o.zstd_level = 0;
  T_EQ_INT(fmt_tw_create(path, &h, &o, &w, &e), FMT_E_ARG);
  T_EQ_U64(count_dir(tmpdir), 0);
}

int main(void) {
  const char *base = getenv("TMPDIR");
  snprintf(tmpdir, sizeof tmpdir, "%s/test_trace.XXXXXX", base ? base : "/tmp");
  if (!mkdtemp(tmpdir)) { perror("mkdtemp"); return 1; }
  test_round_trips();
  test_thread_determinism();
  test_many_units_few_files();
  test_empty_runs();
  test_writer_errors();
  rmdir(tmpdir);
  return t_done();
}
