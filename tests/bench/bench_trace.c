/*
** bench_trace.c: the trace-format benchmark (executable bench_trace).
**
** The question this program answers is whether octrace's trace format
** (formats/trace_records.md, trace_container.md) earns its complexity: is
** it smaller and faster to decode than the obvious alternative, the node
** codes stored as raw 64-bit integers and squeezed by zstd?  Both run in
** the same process on the same data, so the ratios hold on any machine even
** though the absolute numbers do not.
**
** The run, per octree depth (10 and 14; --smoke: 6 and 8 at 64x48):
**
**   1. Generate the synthetic trace (tests/bench/synth.h) for 640x480 rays
**      in 2x2 tiles, all on one unit, and keep every code in memory.
**   2. For each writer setting in WRITE_CONFIGS, write the trace with
**      fmt_tw_* into a temporary directory, timing create..close; report
**      file bytes per access and encode M accesses/s.
**   3. Open it with fmt_tr_open and decode every chunk with one decoder on
**      one thread, checking codes, ray boundaries and hit counts against
**      the generated trace (any difference is fatal), then time the best of
**      --reps full decodes: decode M accesses/s per core.
**   4. The baseline: the codes as little-endian uint64, compressed with
**      ZSTD_compressCCtx at BASELINE_LEVEL in frames of BASELINE_FRAME
**      accesses; bytes per access, compress speed, and the best of --reps
**      decompressions (checked against the codes once).
**   5. Print a Markdown report (machine, trace sizes, one table row per
**      setting, ratios against the baseline) to stdout and, with --out, to
**      a file written atomically through fmt_afile.
**
** The comparison is tilted against octrace, not for it: a decoded octrace
** chunk carries ray boundaries, the unit and hit counts and has passed a
** checksum, while the baseline yields only the codes.
** The octrace decode reads each chunk from the file (page cache) while the
** baseline decompresses from memory; the encode time includes the fsync
** that fmt_tw_close does.
**
** Options: --smoke (tiny sizes, one repetition, small chunks so that the
** multi-chunk paths are covered: a correctness run for ctest, its speeds
** mean nothing), --reps N (1..1000, default 5), --out FILE.  Exit status 0
** on success, 1 on a failure or a mismatch, 2 on a bad command line.
*/
#include "fmt.h"
#include "synth.h"

#include <errno.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <zstd.h>

#ifndef OCTRACE_VERSION
#define OCTRACE_VERSION "unknown"
#endif

/* Writer settings measured, in table order.  Level 9 with the ray prefix
** is the writer's default; 3 and 19 bracket it; level 9 without the prefix
** shows what the prefix coding buys. */
typedef struct write_config {
  int level;                     /* zstd level */
  int ray_prefix;                /* fmt_write_opts.ray_prefix */
} write_config;
static const write_config WRITE_CONFIGS[] = {{3, 1}, {9, 1}, {19, 1}, {9, 0}};
#define N_CONFIGS (sizeof WRITE_CONFIGS / sizeof WRITE_CONFIGS[0])

/* Baseline zstd level.  19 is the strongest non-"ultra" level, the one a
** person would pick to make raw codes small.  Default 19. */
#define BASELINE_LEVEL 19

/* Accesses per baseline frame.  Equal to the writer's default chunk size
** (1 << 20), so both sides compress with the same granularity and could be
** decoded in parallel the same way.  Default 1 << 20. */
#define BASELINE_FRAME ((size_t)1 << 20)

/* Chunk size used by --smoke, so that its small traces still span several
** chunks.  Full runs use the writer's default.  Default 4096. */
#define SMOKE_CHUNK_ACCESSES 4096u

/* Default number of timed repetitions for decodes (best one reported). */
#define DEFAULT_REPS 5

/* ------------------------------------------------------------------------ */
/* Failure handling and temporary files                                     */
/* ------------------------------------------------------------------------ */

static char g_tmpdir[4096];      /* temporary directory, "" if none */
static char g_tmpfile[4200];     /* trace being measured, "" if none */
static volatile uint64_t g_sink; /* keeps the timed decodes observable */

static void cleanup(void) {
  if (g_tmpfile[0]) unlink(g_tmpfile);
  g_tmpfile[0] = 0;
  if (g_tmpdir[0]) rmdir(g_tmpdir);
  g_tmpdir[0] = 0;
}

/* Print "bench_trace: <message>" on one line, remove the temporary files
** and exit 1. */
static void die(const char *fmt, ...) __attribute__((format(printf, 1, 2), noreturn));
static void die(const char *fmt, ...) {
  va_list ap;
  fprintf(stderr, "bench_trace: ");
  va_start(ap, fmt);
  vfprintf(stderr, fmt, ap);
  va_end(ap);
  fputc('\n', stderr);
  cleanup();
  exit(1);
}

/* die() with "<path>: <what>: <formatted err>". */
static void die_fmt(const char *path, const char *what, const fmt_error *err)
    __attribute__((noreturn));
static void die_fmt(const char *path, const char *what, const fmt_error *err) {
  char buf[256];
  fmt_error_format(err, buf, sizeof buf);
  die("%s: %s: %s", path, what, buf);
}

static void *xmalloc(size_t n) {
  void *p = malloc(n ? n : 1);
  if (!p) die("out of memory");
  return p;
}

static void *xrealloc(void *p, size_t n) {
  p = realloc(p, n ? n : 1);
  if (!p) die("out of memory");
  return p;
}

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* ------------------------------------------------------------------------ */
/* 1. The generated trace                                                   */
/* ------------------------------------------------------------------------ */

typedef struct gen_trace {
  syn_scene *scene;
  unsigned depth, width, height, tile;
  size_t rays;                   /* width * height */
  uint64_t *codes;               /* every read, ray after ray */
  size_t n_codes;
  size_t *ray_start;             /* rays + 1 offsets into codes */
  unsigned char *hit;            /* per ray: 1 if it hit a voxel */
  uint64_t hits;                 /* rays that hit */
  uint64_t misses;               /* rays that read nothing */
  uint64_t voxels;               /* occupied voxels at depth D */
  double seconds;                /* generation time */
} gen_trace;

/* Trace every pixel in tiled order into g.  The per-ray buffer starts at a
** size that covers typical rays and grows on demand (syn_ray reports the
** full length when its buffer is short). */
static void gen_trace_make(gen_trace *g, unsigned depth, unsigned width,
                           unsigned height, unsigned tile) {
  size_t cap = 1024 + 64 * (size_t)depth, codes_cap = 1 << 20, r = 0;
  uint64_t *ray = xmalloc(cap * sizeof *ray);
  syn_tiles it;
  unsigned px, py;
  double t0 = now();

  memset(g, 0, sizeof *g);
  g->scene = syn_create(depth, width, height);
  if (!g->scene) die("cannot create the synthetic scene");
  g->depth = depth;
  g->width = width;
  g->height = height;
  g->tile = tile;
  g->rays = (size_t)width * height;
  g->codes = xmalloc(codes_cap * sizeof *g->codes);
  g->ray_start = xmalloc((g->rays + 1) * sizeof *g->ray_start);
  g->hit = xmalloc(g->rays);
  syn_tiles_init(&it, width, height, tile);
  while (syn_tiles_next(&it, &px, &py)) {
    int hit;
    size_t n = syn_ray(g->scene, px, py, ray, cap, &hit);
    if (n > cap) {
      cap = n;
      ray = xrealloc(ray, cap * sizeof *ray);
      syn_ray(g->scene, px, py, ray, cap, &hit);
    }
    while (g->n_codes + n > codes_cap) {
      codes_cap *= 2;
      g->codes = xrealloc(g->codes, codes_cap * sizeof *g->codes);
    }
    memcpy(g->codes + g->n_codes, ray, n * sizeof *ray);
    g->ray_start[r] = g->n_codes;
    g->hit[r] = (unsigned char)hit;
    g->hits += (uint64_t)hit;
    g->misses += n == 0;
    g->n_codes += n;
    r++;
  }
  g->ray_start[r] = g->n_codes;
  g->seconds = now() - t0;
  g->voxels = syn_voxel_count(g->scene);
  free(ray);
}

static void gen_trace_free(gen_trace *g) {
  syn_free(g->scene);
  free(g->codes);
  free(g->ray_start);
  free(g->hit);
}

/* ------------------------------------------------------------------------ */
/* 2. Writing                                                               */
/* ------------------------------------------------------------------------ */

static void fill_header(const gen_trace *g, fmt_trace_header *h) {
  const syn_info *in = syn_get_info(g->scene);
  int i;
  fmt_trace_header_init(h);
  snprintf(h->scene, sizeof h->scene, "synthetic sphere shell r=%g",
           in->radius);
  snprintf(h->creator, sizeof h->creator, "bench_trace %s", OCTRACE_VERSION);
  h->depth = g->depth;
  h->voxel_hash = 0;             /* not computed for the synthetic scene */
  h->voxel_count = g->voxels;
  for (i = 0; i < 3; i++) {
    h->root_origin[i] = in->root_origin[i];
    h->eye[i] = in->eye[i];
    h->target[i] = in->target[i];
    h->up[i] = in->up[i];
  }
  h->root_size = in->root_size;
  h->width = g->width;
  h->height = g->height;
  h->tile = g->tile;
  h->units = 1;
  h->assign = FMT_ASSIGN_BLOCK;
  h->traversal = FMT_TRAV_ORDERED;
  h->precision = FMT_PREC_DOUBLE;
  h->projection = FMT_PROJ_PERSPECTIVE;
  h->traversal_param = 0;
  h->fov = in->fov;
}

/* Write g to path with the given setting; returns the seconds taken from
** create to a successful close. */
static double write_trace(const gen_trace *g, const char *path,
                          const write_config *cfg, uint32_t chunk_accesses) {
  fmt_trace_header h;
  fmt_write_opts o;
  fmt_trace_writer *w = NULL;
  fmt_error err;
  fmt_status st;
  size_t r;
  double t0;

  fill_header(g, &h);
  fmt_write_opts_default(&o);
  o.codec = FMT_CODEC_ZSTD;
  o.zstd_level = cfg->level;
  o.ray_prefix = cfg->ray_prefix;
  if (chunk_accesses) o.chunk_accesses = chunk_accesses;
  memset(&err, 0, sizeof err);

  t0 = now();
  st = fmt_tw_create(path, &h, &o, &w, &err);
  if (st != FMT_OK) die_fmt(path, "cannot create", &err);
  for (r = 0; r < g->rays; r++) {
    size_t a = g->ray_start[r], b = g->ray_start[r + 1];
    st = fmt_tw_ray(w, 0, g->codes + a, b - a, g->hit[r]);
    if (st != FMT_OK) die("%s: writing a ray: %s", path, fmt_strerror(st));
  }
  st = fmt_tw_close(w, &err);
  if (st != FMT_OK) die_fmt(path, "cannot close", &err);
  t0 = now() - t0;
  fmt_tw_free(w);
  return t0;
}

/* ------------------------------------------------------------------------ */
/* 3. Reading                                                               */
/* ------------------------------------------------------------------------ */

/* Decode every chunk of path and compare it with g: header geometry, unit,
** ray numbering, ray boundaries, codes, hit counts and footer totals.  Any
** difference ends the program. */
static void check_trace(const gen_trace *g, const char *path) {
  fmt_trace_reader *r = NULL;
  fmt_decoder *d;
  fmt_error err;
  fmt_status st;
  const fmt_trace_header *h;
  const fmt_unit_stats *tot;
  size_t nch, i, ray = 0;

  memset(&err, 0, sizeof err);
  st = fmt_tr_open(path, &r, &err);
  if (st != FMT_OK) die_fmt(path, "cannot open", &err);
  h = fmt_tr_header(r);
  if (h->depth != g->depth || h->width != g->width || h->height != g->height
      || h->units != 1 || h->voxel_count != g->voxels)
    die("%s: %s", path, "header differs from the one written");
  d = fmt_decoder_create();
  if (!d) die("out of memory");
  nch = fmt_tr_chunk_count(r);
  for (i = 0; i < nch; i++) {
    fmt_chunk c;
    uint32_t j;
    uint64_t hits = 0;
    st = fmt_tr_decode(r, i, d, &c, &err);
    if (st != FMT_OK) die_fmt(path, "cannot decode", &err);
    if (c.unit != 0 || c.first_ray != ray || ray + c.ray_count > g->rays
        || c.ray_start[0] != 0)
      die("%s: decoded trace differs: chunk %zu: unit %u, first ray %llu, "
          "%u rays; expected unit 0, first ray %zu of %zu", path, i,
          (unsigned)c.unit, (unsigned long long)c.first_ray,
          (unsigned)c.ray_count, ray, g->rays);
    for (j = 0; j < c.ray_count; j++, ray++) {
      size_t a = g->ray_start[ray], n = g->ray_start[ray + 1] - a;
      size_t ca = c.ray_start[j], cn = c.ray_start[j + 1] - ca;
      if (cn != n)
        die("%s: decoded trace differs: ray %zu (chunk %zu): %zu codes "
            "decoded, %zu generated", path, ray, i, cn, n);
      if (memcmp(c.codes + ca, g->codes + a, n * sizeof *g->codes)) {
        size_t e = 0;
        while (c.codes[ca + e] == g->codes[a + e]) e++;
        die("%s: decoded trace differs: ray %zu (chunk %zu) read %zu: "
            "decoded 0x%llx, generated 0x%llx", path, ray, i, e,
            (unsigned long long)c.codes[ca + e],
            (unsigned long long)g->codes[a + e]);
      }
      hits += g->hit[ray];
    }
    if (c.hit_count != hits || c.access_count != c.ray_start[c.ray_count])
      die("%s: decoded trace differs: chunk %zu: hit count %u, expected "
          "%llu; access count %u, rays span %u", path, i,
          (unsigned)c.hit_count, (unsigned long long)hits,
          (unsigned)c.access_count, (unsigned)c.ray_start[c.ray_count]);
  }
  tot = fmt_tr_total_stats(r);
  if (ray != g->rays || tot->rays != g->rays || tot->hits != g->hits
      || tot->accesses != g->n_codes)
    die("%s: %s", path, "decoded trace differs: ray, hit or access totals");
  fmt_decoder_free(d);
  fmt_tr_free(r);
}

/* Best time of reps single-threaded decodes of every chunk of path. */
static double time_decode(const char *path, unsigned reps, uint64_t *sink) {
  fmt_trace_reader *r = NULL;
  fmt_decoder *d;
  fmt_error err;
  fmt_status st;
  size_t nch, i;
  unsigned k;
  double best = 1e300;

  memset(&err, 0, sizeof err);
  st = fmt_tr_open(path, &r, &err);
  if (st != FMT_OK) die_fmt(path, "cannot open", &err);
  d = fmt_decoder_create();
  if (!d) die("out of memory");
  nch = fmt_tr_chunk_count(r);
  for (k = 0; k < reps; k++) {
    double t0 = now();
    for (i = 0; i < nch; i++) {
      fmt_chunk c;
      st = fmt_tr_decode(r, i, d, &c, &err);
      if (st != FMT_OK) die_fmt(path, "cannot decode", &err);
      *sink += c.access_count ? c.codes[c.access_count - 1] : 0;
    }
    t0 = now() - t0;
    if (t0 < best) best = t0;
  }
  fmt_decoder_free(d);
  fmt_tr_free(r);
  return best;
}

/* ------------------------------------------------------------------------ */
/* 4. The baseline                                                          */
/* ------------------------------------------------------------------------ */

typedef struct baseline {
  size_t bytes;                  /* total compressed bytes */
  double enc_seconds;            /* compression time */
  double dec_seconds;            /* best decompression time */
} baseline;

static void put_le64(unsigned char *p, uint64_t v) {
  int i;
  for (i = 0; i < 8; i++) p[i] = (unsigned char)(v >> (8 * i));
}

static uint64_t get_le64(const unsigned char *p) {
  uint64_t v = 0;
  int i;
  for (i = 7; i >= 0; i--) v = v << 8 | p[i];
  return v;
}

/* Compress the codes as little-endian uint64 frames of BASELINE_FRAME
** accesses, then time reps decompressions into a uint64 array.
**
**   1. Serialize the codes byte by byte (little-endian).
**   2. Compress each frame with one context; keep every frame.
**   3. Decompress all frames, reps times, keeping the best time.  On a
**      little-endian host the decompressed bytes are the uint64 values; on
**      a big-endian one a swap pass is part of the timed work.
**   4. Check the values against the codes.
*/
static void run_baseline(const gen_trace *g, unsigned reps, baseline *out) {
  size_t n = g->n_codes, nf = (n + BASELINE_FRAME - 1) / BASELINE_FRAME, f, i;
  unsigned char *raw = xmalloc(n * 8);
  unsigned char **frame = xmalloc((nf ? nf : 1) * sizeof *frame);
  size_t *fsize = xmalloc((nf ? nf : 1) * sizeof *fsize);
  uint64_t *dec = xmalloc(n * sizeof *dec);
  const uint16_t probe = 1;
  int little = *(const unsigned char *)&probe == 1;
  ZSTD_CCtx *cc = ZSTD_createCCtx();
  ZSTD_DCtx *dc = ZSTD_createDCtx();
  unsigned k;
  double t0;

  if (!cc || !dc) die("out of memory");
  memset(out, 0, sizeof *out);
  /* 1. */
  for (i = 0; i < n; i++) put_le64(raw + 8 * i, g->codes[i]);
  /* 2. */
  t0 = now();
  for (f = 0; f < nf; f++) {
    size_t a = f * BASELINE_FRAME, m = n - a < BASELINE_FRAME ? n - a : BASELINE_FRAME;
    size_t bound = ZSTD_compressBound(m * 8), z;
    frame[f] = xmalloc(bound);
    z = ZSTD_compressCCtx(cc, frame[f], bound, raw + 8 * a, m * 8,
                          BASELINE_LEVEL);
    if (ZSTD_isError(z)) die("baseline: ZSTD_compress: %s", ZSTD_getErrorName(z));
    fsize[f] = z;
    out->bytes += z;
  }
  out->enc_seconds = now() - t0;
  /* 3. */
  out->dec_seconds = 1e300;
  for (k = 0; k < reps; k++) {
    t0 = now();
    for (f = 0; f < nf; f++) {
      size_t a = f * BASELINE_FRAME, m = n - a < BASELINE_FRAME ? n - a : BASELINE_FRAME;
      size_t z = ZSTD_decompressDCtx(dc, dec + a, m * 8, frame[f], fsize[f]);
      if (ZSTD_isError(z) || z != m * 8)
        die("baseline: ZSTD_decompress: %s",
            ZSTD_isError(z) ? ZSTD_getErrorName(z) : "short frame");
      if (!little) {
        for (i = a; i < a + m; i++) dec[i] = get_le64((unsigned char *)(dec + i));
      }
    }
    t0 = now() - t0;
    if (t0 < out->dec_seconds) out->dec_seconds = t0;
  }
  /* 4. */
  if (n && memcmp(dec, g->codes, n * sizeof *dec))
    die("baseline: decompressed codes differ from the generated ones");
  for (f = 0; f < nf; f++) free(frame[f]);
  free(frame);
  free(fsize);
  free(raw);
  free(dec);
  ZSTD_freeCCtx(cc);
  ZSTD_freeDCtx(dc);
}

/* ------------------------------------------------------------------------ */
/* 5. Report and main                                                       */
/* ------------------------------------------------------------------------ */

/* The "model name" of the first CPU in /proc/cpuinfo, or "unknown". */
static void cpu_model(char *buf, size_t n) {
  FILE *f = fopen("/proc/cpuinfo", "r");
  char line[512];
  snprintf(buf, n, "unknown");
  if (!f) return;
  while (fgets(line, sizeof line, f)) {
    char *colon = strchr(line, ':');
    if (strncmp(line, "model name", 10) == 0 && colon) {
      size_t l;
      colon++;
      while (*colon == ' ' || *colon == '\t') colon++;
      l = strcspn(colon, "\n");
      snprintf(buf, n, "%.*s", (int)l, colon);
      break;
    }
  }
  fclose(f);
}

static double mrate(size_t accesses, double seconds) {
  return seconds > 0 ? (double)accesses / seconds / 1e6 : 0.0;
}

/* A bad command line: one line naming the problem, exit 2. */
static void usage_error(const char *fmt, ...)
    __attribute__((format(printf, 1, 2), noreturn));
static void usage_error(const char *fmt, ...) {
  va_list ap;
  fprintf(stderr, "bench_trace: ");
  va_start(ap, fmt);
  vfprintf(stderr, fmt, ap);
  va_end(ap);
  fprintf(stderr, " (usage: bench_trace [--smoke] [--reps N] [--out FILE])\n");
  cleanup();
  exit(2);
}

/* Run the benchmark.
**
**   1. Parse the options.
**   2. Make the temporary directory; print the machine section.
**   3. Per depth: generate, then per write setting write, check and time
**      the decode; then the baseline; then the table and the ratios.
**   4. Emit the report to stdout and, with --out, atomically to the file.
*/
int main(int argc, char **argv) {
  int smoke = 0, reps_set = 0, i;
  unsigned reps = DEFAULT_REPS, width, height, depths[2], di;
  const char *out_path = NULL, *tmp;
  char cpu[256], *report = NULL;
  size_t report_len = 0;
  uint64_t sink = 0;
  FILE *rep;

  /* 1. */
  for (i = 1; i < argc; i++) {
    if (strcmp(argv[i], "--smoke") == 0) {
      smoke = 1;
    } else if (strcmp(argv[i], "--reps") == 0) {
      char *end;
      unsigned long v;
      if (i + 1 >= argc) usage_error("%s needs a value", argv[i]);
      errno = 0;
      v = strtoul(argv[++i], &end, 10);
      if (errno || end == argv[i] || *end || v < 1 || v > 1000 || argv[i][0] == '-')
        usage_error("--reps: '%s' is not a number in 1..1000", argv[i]);
      reps = (unsigned)v;
      reps_set = 1;
    } else if (strcmp(argv[i], "--out") == 0) {
      if (i + 1 >= argc) usage_error("%s needs a value", argv[i]);
      out_path = argv[++i];
    } else {
      usage_error("unknown option '%s'", argv[i]);
    }
  }
  if (smoke && !reps_set) reps = 1;
  width = smoke ? 64 : SYN_DEFAULT_WIDTH;
  height = smoke ? 48 : SYN_DEFAULT_HEIGHT;
  depths[0] = smoke ? 6 : 10;
  depths[1] = smoke ? 8 : 14;

  /* 2. */
  tmp = getenv("TMPDIR");
  if (!tmp || !*tmp) tmp = "/tmp";
  snprintf(g_tmpdir, sizeof g_tmpdir, "%s/bench_trace.XXXXXX", tmp);
  if (!mkdtemp(g_tmpdir)) {
    char where[sizeof g_tmpdir];
    snprintf(where, sizeof where, "%s", g_tmpdir);
    g_tmpdir[0] = 0;
    die("%s: cannot create a temporary directory: %s", where, strerror(errno));
  }
  rep = open_memstream(&report, &report_len);
  if (!rep) die("out of memory");
  cpu_model(cpu, sizeof cpu);
  fprintf(rep, "# octrace trace format benchmark%s\n\n", smoke ? " (smoke run: speeds are meaningless)" : "");
  fprintf(rep, "- machine: %ld cores online, %s\n", sysconf(_SC_NPROCESSORS_ONLN), cpu);
  fprintf(rep, "- octrace %s, zstd %s\n", OCTRACE_VERSION, ZSTD_versionString());
  fprintf(rep, "- scene: synthetic sphere shell (tests/bench/synth.h), %ux%u rays, "
          "%ux%u tiles, 1 unit, ordered traversal\n", width, height,
          (unsigned)SYN_DEFAULT_TILE, (unsigned)SYN_DEFAULT_TILE);
  fprintf(rep, "- decode: one thread, best of %u; baseline: raw uint64 LE, zstd "
          "level %d, frames of %zu accesses\n", reps, BASELINE_LEVEL, BASELINE_FRAME);

  /* 3. */
  for (di = 0; di < 2; di++) {
    gen_trace g;
    baseline b;
    double enc[N_CONFIGS], dec[N_CONFIGS], bpa_base;
    uint64_t size[N_CONFIGS];
    size_t chunks[N_CONFIGS];
    size_t c;

    gen_trace_make(&g, depths[di], width, height, SYN_DEFAULT_TILE);
    for (c = 0; c < N_CONFIGS; c++) {
      fmt_trace_reader *r = NULL;
      fmt_error err;
      snprintf(g_tmpfile, sizeof g_tmpfile, "%s/d%u_l%d_p%d.trace", g_tmpdir,
               g.depth, WRITE_CONFIGS[c].level, WRITE_CONFIGS[c].ray_prefix);
      enc[c] = write_trace(&g, g_tmpfile, &WRITE_CONFIGS[c],
                           smoke ? SMOKE_CHUNK_ACCESSES : 0);
      check_trace(&g, g_tmpfile);
      dec[c] = time_decode(g_tmpfile, reps, &sink);
      memset(&err, 0, sizeof err);
      if (fmt_tr_open(g_tmpfile, &r, &err) != FMT_OK)
        die_fmt(g_tmpfile, "cannot open", &err);
      size[c] = fmt_tr_file_size(r);
      chunks[c] = fmt_tr_chunk_count(r);
      fmt_tr_free(r);
      unlink(g_tmpfile);
      g_tmpfile[0] = 0;
    }
    run_baseline(&g, reps, &b);
    bpa_base = g.n_codes ? (double)b.bytes / (double)g.n_codes : 0.0;

    fprintf(rep, "\n## Depth %u\n\n", g.depth);
    fprintf(rep, "%zu rays: %llu hit a voxel, %llu miss the root cube; %zu "
            "accesses (%.2f per ray); %llu voxels; generated in %.2f s\n\n",
            g.rays, (unsigned long long)g.hits, (unsigned long long)g.misses,
            g.n_codes, g.rays ? (double)g.n_codes / (double)g.rays : 0.0,
            (unsigned long long)g.voxels, g.seconds);
    fprintf(rep, "| format | zstd level | ray prefix | chunks | bytes/access | size vs "
            "baseline | encode M acc/s | decode M acc/s/core | decode vs baseline |\n");
    fprintf(rep, "|---|---:|---|---:|---:|---:|---:|---:|---:|\n");
    for (c = 0; c < N_CONFIGS; c++) {
      double bpa = g.n_codes ? (double)size[c] / (double)g.n_codes : 0.0;
      fprintf(rep, "| octrace | %d | %s | %zu | %.4f | %.3f | %.2f | %.1f | %.2f |\n",
              WRITE_CONFIGS[c].level, WRITE_CONFIGS[c].ray_prefix ? "on" : "off",
              chunks[c], bpa, bpa_base > 0 ? bpa / bpa_base : 0.0, mrate(g.n_codes, enc[c]),
              mrate(g.n_codes, dec[c]),
              dec[c] > 0 ? b.dec_seconds / dec[c] : 0.0);
    }
    fprintf(rep, "| raw u64 + zstd | %d | - | %zu | %.4f | 1.000 | %.2f | %.1f | 1.00 |\n",
            BASELINE_LEVEL, (g.n_codes + BASELINE_FRAME - 1) / BASELINE_FRAME, bpa_base, mrate(g.n_codes, b.enc_seconds),
            mrate(g.n_codes, b.dec_seconds));
    for (c = 0; c < N_CONFIGS; c++) {
      if (WRITE_CONFIGS[c].level != 9 || !WRITE_CONFIGS[c].ray_prefix) continue;
      fprintf(rep, "\nDefault writer (level 9, ray prefix) vs baseline: %.2fx "
              "smaller, %.2fx the decode speed.\n",
              size[c] ? (double)b.bytes / (double)size[c] : 0.0,
              dec[c] > 0 ? b.dec_seconds / dec[c] : 0.0);
    }
    gen_trace_free(&g);
  }
  g_sink = sink;
  if (fclose(rep) != 0) die("out of memory");

  /* 4. */
  cleanup();
  fputs(report, stdout);
  fflush(stdout);
  if (out_path) {
    fmt_afile *af = NULL;
    fmt_error err;
    memset(&err, 0, sizeof err);
    if (fmt_afile_open(out_path, &af, &err) != FMT_OK)
      die_fmt(out_path, "cannot write the report", &err);
    if (fputs(report, fmt_afile_stream(af)) == EOF) {
      fmt_afile_free(af);
      die("%s: cannot write the report: %s", out_path, strerror(errno));
    }
    if (fmt_afile_commit(af, &err) != FMT_OK) {
      fmt_afile_free(af);
      die_fmt(out_path, "cannot write the report", &err);
    }
    fmt_afile_free(af);
  }
  free(report);
  return 0;
}
