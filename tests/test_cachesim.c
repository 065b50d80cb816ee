/*
** test_cachesim.c: the cache simulator's fast paths against the naive
** reference (refsim.h), and the properties the issue asks for.
**
** Every case writes a trace through the formats codec (small chunks, so a
** unit's stream crosses many chunk boundaries; several units), runs
** cs_run_trace() on it and compares each (config, unit, level) row with
** what the reference computes from the same reads held in memory: misses,
** hits, compulsory, capacity and conflict must agree exactly, under
** analytic decisions off (every level simulated) and on (levels decided
** without a pass), on 1 and 2 threads.  The cases, in the order main()
** runs them:
**
**   1. Every registered policy (cs_policy_at) on many geometries at once
**      (ways 1 to 8, 32, 64, full; sets 1..64 and counts that are not
**      powers of two under xor; 1- and 8-node lines; index low and xor;
**      caches smaller than the footprint and caches holding all of it;
**      per-depth overrides; unified caches), over three kinds of trace:
**      uniformly random codes over a few depths, octree-like rays
**      (root-to-leaf descents with backtracking, consecutive rays sharing
**      a prefix, as tracegen writes them) and streams of long repeats.
**      On the same rows: OPT misses no more than any other policy.  Then
**      each config alone without the 3C split, whose streams are not cut,
**      and a batch of LRU configs that share all-associativity passes fed
**      such streams.
**   2. Structural checks on every run: rows in the documented order,
**      total rows and CS_UNIT_ALL rows are sums, 3C sums to the misses,
**      OsM reads are the misses, `how` is consistent with the options.
**   3. Hand-computed cases: FIFO and LRU on a short sequence, and LIP and
**      SRRIP on sequences where a repeated read changes the outcome.
**   4. Golden miss counts of every policy on one fixed small trace.
**   5. Bypass = reads, infinite = distinct lines, presets naive and
**      thesis:L, a config mixing kinds and policies across depths, unified
**      caches; then each of these configs run alone, against the same
**      reference (a run's fast paths depend on the mix of its configs).
**   6. Bad traces: a truncated file, and a corrupt payload byte in the
**      middle of a later unit; the run fails with CS_E_TRACE and returns
**      no run.  Impossible geometries, and a block beyond the largest
**      chunk, fail before any pass.
**   7. Windows: one chunk of over 2 x 64 Ki reads, decoded in several
**      windows of whole rays with a ray longer than a window, under LRU,
**      SRRIP and OPT on the geometries of case 1; then with blocks of 1,
**      4096 and 2^20 reads (cs_run_opts.block), and the SRRIP configs next
**      to one cache big enough to make the runner choose big blocks.
**
** Random traces come from t_rand64() (T_SEED changes them); the golden
** trace has its own fixed generator.
*/
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cs.h"
#include "cs_internal.h"
#include "fmt.h"
#include "refsim.h"
#include "t.h"
#include "cs_mtrace.h"

/* ------------------------------------------------------------------------ */
/* Traces in memory                                                         */
/* ------------------------------------------------------------------------ */

/* A random code of depth d, from the generator g. */
static uint64_t code_at(unsigned d, uint64_t (*g)(void)) {
  return (1ull << (3 * d)) | (d ? g() & ((1ull << (3 * d)) - 1) : 0);
}

/* Kind 1: uniformly random codes over depths 0..D-1, rays of 1..24 reads;
** the last unit has no rays at all (its rows are all empty). */
static mtrace *gen_random(unsigned D, unsigned units, size_t rays) {
  mtrace *m = mt_new(D, units);
  for (unsigned u = 0; u + 1 < units; u++)     /* the last unit reads nothing */
    for (size_t r = 0; r < rays; r++) {
      size_t len = 1 + t_randn(24);
      for (size_t i = 0; i < len; i++) mt_read(m, u, code_at((unsigned)t_randn(D), t_rand64));
      mt_end_ray(m, u);
    }
  return m;
}

/* Kind 2: octree-like rays.  The scene is a sparse octree: child o of node
** p exists when a hash of (p, o) says so (about 3 children in 8, at least
** one).  A ray descends from the root to depth D-1 along existing
** children, then visits 0..2 more leaves by popping back to an ancestor,
** re-reading it, and descending again; the next ray starts from the last
** leaf's path, re-chosen below a random depth (a shared prefix). */
static mtrace *gen_octree_g(unsigned D, unsigned units, size_t rays, uint64_t (*g)(void)) {
  mtrace *m = mt_new(D, units);
  for (unsigned u = 0; u < units; u++) {
    uint64_t path[FMT_MORTON_MAX_DEPTH];
    path[0] = 1;
    for (unsigned d = 1; d < D; d++) path[d] = pick_child(path[d - 1], g);
    for (size_t r = 0; r < rays; r++) {
      unsigned keep = 1 + (unsigned)(g() % (D > 1 ? D - 1 : 1));  /* shared prefix */
      for (unsigned d = keep; d < D; d++) path[d] = pick_child(path[d - 1], g);
      for (unsigned d = 0; d < D; d++) mt_read(m, u, path[d]);
      unsigned more = (unsigned)(g() % 3);
      for (unsigned k = 0; k < more && D > 1; k++) {
        unsigned pop = (unsigned)(g() % (D - 1));                 /* back to path[pop] */
        mt_read(m, u, path[pop]);
        for (unsigned d = pop + 1; d < D; d++) {
          path[d] = pick_child(path[d - 1], g);
          mt_read(m, u, path[d]);
        }
      }
      mt_end_ray(m, u);
    }
  }
  return m;
}

/* Kind 3: long repeats.  Each unit has a pool of 5 codes per depth; a ray
** is a few runs, each one code read 1..12 times in a row, or two codes
** read alternately, depths mixed between runs. */
static mtrace *gen_repeats(unsigned D, unsigned units, size_t rays) {
  mtrace *m = mt_new(D, units);
  for (unsigned u = 0; u < units; u++) {
    uint64_t pool[FMT_MORTON_MAX_DEPTH][5];
    for (unsigned d = 0; d < D; d++)
      for (int i = 0; i < 5; i++) pool[d][i] = code_at(d, t_rand64);
    for (size_t r = 0; r < rays; r++) {
      unsigned runs = 1 + (unsigned)t_randn(4);
      for (unsigned k = 0; k < runs; k++) {
        unsigned d = (unsigned)t_randn(D);
        uint64_t a = pool[d][t_randn(5)], b = pool[d][t_randn(5)];
        unsigned len = 1 + (unsigned)t_randn(12);
        int alt = t_randn(3) == 0;
        for (unsigned i = 0; i < len; i++) mt_read(m, u, alt && (i & 1) ? b : a);
      }
      mt_end_ray(m, u);
    }
  }
  return m;
}

/* ------------------------------------------------------------------------ */
/* Runs and their checks                                                    */
/* ------------------------------------------------------------------------ */

static int is_pow2(uint64_t x) { return x && !(x & (x - 1)); }

/* Whether level l misses exactly where LRU does: LRU, any policy at one
** way, tree or bit pseudo-LRU at two (the levels cachesim may answer with
** LRU's curve or all-associativity pass). */
static int lru_equal(const cs_level_cfg *l) {
  const char *p = cs_policy_name(l->policy);
  uint64_t ways = l->lines / cs_level_sets(l);
  return !strcmp(p, "lru") || ways == 1 ||
         (ways == 2 && (!strcmp(p, "plru") || !strcmp(p, "bitplru")));
}

static unsigned nlevels(const cs_config *c, unsigned depth) { return c->unified ? 1 : depth; }

/* The reference rows of every config: ref[ci] has units * nlevels entries. */
static ref_counts **ref_all(const mtrace *m, const cs_config *cf, size_t n) {
  ref_counts **ref = calloc(n, sizeof *ref);
  ref_trace t = mt_ref(m).t;
  for (size_t ci = 0; ci < n; ci++) {
    ref[ci] = calloc((size_t)m->units * nlevels(&cf[ci], m->depth), sizeof **ref);
    if (!T_CHECK(ref_config(&cf[ci], &t, ref[ci]) == 0))
      fprintf(stderr, "  reference cannot run config '%s'\n", cf[ci].name);
  }
  return ref;
}
static void ref_free(ref_counts **ref, size_t n) {
  for (size_t ci = 0; ci < n; ci++) free(ref[ci]);
  free(ref);
}

static unsigned long mismatches;    /* printed so far (the first few only) */
static unsigned long how_seen[8];   /* unit rows with reads, by cs_how */

/* Report one field of one row. */
static int field_ok(const char *what, const char *cname, int unit, int level,
                    const char *field, int64_t want, int64_t got) {
  if (want == got) return 1;
  if (mismatches++ < 6)
    fprintf(stderr, "  %s: config '%s' unit %d level %d: %s expected %lld got %lld\n", what,
            cname, unit, level, field, (long long)want, (long long)got);
  return 0;
}

/* The cache of (config, depth) as the reference resolves it. */
static const cs_level_cfg *level_of(const cs_config *c, int level) {
  if (level < 0) return &c->unified_cfg;
  return c->level[level].kind != CS_KIND_UNSET ? &c->level[level] : &c->deflt;
}

/* Check a run against the reference.
**   1. the row count and order: per config, each unit's levels then its
**      total, then the CS_UNIT_ALL rows in the same shape;
**   2. each unit row: the reference's numbers, OsM reads = misses, naive
**      reads = reads, bytes, and `how` consistent with the options;
**   3. each total row is the sum of its unit's levels; each CS_UNIT_ALL
**      row the sum over units (cache bytes: units times one unit's);
**   4. 3C sums to the misses wherever it is known.
** Returns the number of rows that failed. */
static unsigned long check_run(const char *what, const cs_run *run, const cs_config *cf,
                               size_t n, const mtrace *m, ref_counts *const *ref,
                               int analytic, int three_c) {
  unsigned long bad = 0;
  size_t want_rows = 0;
  mismatches = 0;
  for (size_t ci = 0; ci < n; ci++) want_rows += (m->units + 1) * (nlevels(&cf[ci], m->depth) + 1);
  if (!T_EQ_U64(cs_run_result_count(run), want_rows)) return 1;
  size_t k = 0;
  for (size_t ci = 0; ci < n; ci++) {
    const cs_config *c = &cf[ci];
    unsigned nl = nlevels(c, m->depth);
    const cs_result *base = cs_run_result(run, k);
    for (unsigned ui = 0; ui <= m->units; ui++) {
      int unit = ui == m->units ? CS_UNIT_ALL : (int)ui;
      cs_result sum;
      memset(&sum, 0, sizeof sum);
      for (unsigned li = 0; li <= nl; li++, k++) {
        const cs_result *r = cs_run_result(run, k);
        /* cs.h names no level for the unified cache's row; it is negative
        ** and not the L2's (today -1, the value of CS_LEVEL_TOTAL too), so
        ** rows are told apart by position. */
        int total = li == nl;
        int level = total ? CS_LEVEL_TOTAL : c->unified ? -1 : (int)li;
        int ok = 1;                                                      /* 1 */
        ok &= field_ok(what, c->name, unit, level, "row config", (int64_t)ci, (int64_t)r->config);
        ok &= field_ok(what, c->name, unit, level, "row unit", unit, r->unit);
        if (c->unified && !total)
          ok &= field_ok(what, c->name, unit, level, "unified row level < 0, not l2", 1,
                         r->level < 0 && r->level != CS_LEVEL_L2);
        else
          ok &= field_ok(what, c->name, unit, level, "row level", level, r->level);
        if (!ok) { bad++; continue; }
        ok &= field_ok(what, c->name, unit, level, "hits + misses", (int64_t)r->accesses,
                       (int64_t)(r->hits + r->misses));
        if (r->three_c)                                                  /* 4 */
          ok &= field_ok(what, c->name, unit, level, "3C sum", (int64_t)r->misses,
                         (int64_t)r->compulsory + r->capacity + r->conflict);
        ok &= field_ok(what, c->name, unit, level, "osm_reads", (int64_t)r->misses,
                       (int64_t)r->osm_reads);
        ok &= field_ok(what, c->name, unit, level, "naive_reads", (int64_t)r->accesses,
                       (int64_t)r->naive_reads);
        if (!total && unit != CS_UNIT_ALL) {            /* 2 */
          const ref_counts *rc = &ref[ci][ui * nl + (c->unified ? 0 : li)];
          const cs_level_cfg *l = level_of(c, level);
          ok &= field_ok(what, c->name, unit, level, "accesses", (int64_t)rc->accesses,
                         (int64_t)r->accesses);
          ok &= field_ok(what, c->name, unit, level, "misses", (int64_t)rc->misses,
                         (int64_t)r->misses);
          ok &= field_ok(what, c->name, unit, level, "hits", (int64_t)rc->hits, (int64_t)r->hits);
          /* 3C is known for every row when asked for, except a unified
          ** bypass (the footer has no distinct count of all depths). */
          int want_3c = three_c && !(c->unified && l->kind == CS_KIND_BYPASS);
          if (want_3c) ok &= field_ok(what, c->name, unit, level, "three_c", 1, r->three_c);
          if (r->three_c) {
            ok &= field_ok(what, c->name, unit, level, "compulsory", (int64_t)rc->compulsory,
                           (int64_t)r->compulsory);
            ok &= field_ok(what, c->name, unit, level, "capacity",
                           (int64_t)rc->fa_misses - (int64_t)rc->compulsory, r->capacity);
            ok &= field_ok(what, c->name, unit, level, "conflict",
                           (int64_t)rc->misses - (int64_t)rc->fa_misses, r->conflict);
          }
          double cb = l->kind == CS_KIND_CACHE
                          ? (double)l->lines * (l->tag_bits + l->data_bits) / 8.0 : 0.0;
          ok &= field_ok(what, c->name, unit, level, "cache_bytes", (int64_t)cb,
                         (int64_t)r->cache_bytes);
          uint32_t ln = l->kind != CS_KIND_BYPASS && l->line_nodes == 8 ? 8 : 1;
          ok &= field_ok(what, c->name, unit, level, "osm_bytes",
                         (int64_t)(r->misses * 2 * ln), (int64_t)r->osm_bytes);
          /* `how` is decided per (config, level) for the whole trace, but
          ** a row with no reads (a unit that never reads the level, or a
          ** level no unit reads) is empty. */
          int how = r->how;
          if (rc->accesses && how >= 0 && how < 8) how_seen[how]++;
          uint64_t level_reads = 0;
          for (unsigned u = 0; u < m->units; u++)
            level_reads += ref[ci][u * nl + (c->unified ? 0 : li)].accesses;
          if (level_reads == 0 || rc->accesses == 0)
            ok &= field_ok(what, c->name, unit, level, "how", CS_HOW_EMPTY, how);
          else if (l->kind == CS_KIND_BYPASS)
            ok &= field_ok(what, c->name, unit, level, "how", CS_HOW_BYPASS, how);
          else if (l->kind == CS_KIND_INFINITE)
            ok &= field_ok(what, c->name, unit, level, "how", CS_HOW_INFINITE, how);
          else if (!analytic)
            ok &= field_ok(what, c->name, unit, level, "how", CS_HOW_SIMULATED, how);
          else if (how == CS_HOW_CURVE)     /* fully associative, or 2^k sets, index low */
            ok &= field_ok(what, c->name, unit, level, "curve only for LRU or its equals", 1,
                           lru_equal(l) &&
                           (cs_level_sets(l) == 1 ||
                            (l->index == CS_INDEX_LOW && is_pow2(cs_level_sets(l)))));
          else if (how != CS_HOW_FITS)
            ok &= field_ok(what, c->name, unit, level, "how", CS_HOW_SIMULATED, how);
        }
        if (unit == CS_UNIT_ALL && !total) {            /* 3 */
          cs_result s;
          memset(&s, 0, sizeof s);
          for (unsigned u = 0; u < m->units; u++) {
            const cs_result *q = base + u * (nl + 1) + li;
            s.accesses += q->accesses; s.hits += q->hits; s.misses += q->misses;
            s.compulsory += q->compulsory; s.capacity += q->capacity;
            s.conflict += q->conflict; s.osm_bytes += q->osm_bytes;
          }
          ok &= field_ok(what, c->name, unit, level, "all accesses", (int64_t)s.accesses, (int64_t)r->accesses);
          ok &= field_ok(what, c->name, unit, level, "all hits", (int64_t)s.hits, (int64_t)r->hits);
          ok &= field_ok(what, c->name, unit, level, "all misses", (int64_t)s.misses, (int64_t)r->misses);
          ok &= field_ok(what, c->name, unit, level, "all compulsory", (int64_t)s.compulsory, (int64_t)r->compulsory);
          ok &= field_ok(what, c->name, unit, level, "all capacity", s.capacity, r->capacity);
          ok &= field_ok(what, c->name, unit, level, "all conflict", s.conflict, r->conflict);
          ok &= field_ok(what, c->name, unit, level, "all osm_bytes", (int64_t)s.osm_bytes, (int64_t)r->osm_bytes);
          ok &= field_ok(what, c->name, unit, level, "all cache_bytes",
                         (int64_t)(base[li].cache_bytes * m->units), (int64_t)r->cache_bytes);
        }
        if (total) {
          ok &= field_ok(what, c->name, unit, level, "total accesses", (int64_t)sum.accesses, (int64_t)r->accesses);
          ok &= field_ok(what, c->name, unit, level, "total hits", (int64_t)sum.hits, (int64_t)r->hits);
          ok &= field_ok(what, c->name, unit, level, "total misses", (int64_t)sum.misses, (int64_t)r->misses);
          ok &= field_ok(what, c->name, unit, level, "total compulsory", (int64_t)sum.compulsory, (int64_t)r->compulsory);
          ok &= field_ok(what, c->name, unit, level, "total capacity", sum.capacity, r->capacity);
          ok &= field_ok(what, c->name, unit, level, "total conflict", sum.conflict, r->conflict);
          ok &= field_ok(what, c->name, unit, level, "total cache_bytes", (int64_t)sum.cache_bytes, (int64_t)r->cache_bytes);
          ok &= field_ok(what, c->name, unit, level, "total osm_bytes", (int64_t)sum.osm_bytes, (int64_t)r->osm_bytes);
        } else {
          sum.accesses += r->accesses; sum.hits += r->hits; sum.misses += r->misses;
          sum.compulsory += r->compulsory; sum.capacity += r->capacity;
          sum.conflict += r->conflict; sum.cache_bytes += r->cache_bytes;
          sum.osm_bytes += r->osm_bytes;
        }
        if (!ok) bad++;
      }
    }
  }
  return bad;
}

/* Run the configs once, in one mode, and check every row against the
** reference; label names the run in the messages.  The run is returned
** when keep is set (NULL if it failed), else freed. */
static cs_run *run_checked(const char *label, const char *path, const cs_config *cf, size_t n,
                           const mtrace *m, ref_counts *const *ref, int analytic,
                           unsigned threads, int three_c, int keep) {
  cs_status st;
  cs_diag diag;
  cs_run *run = run_path(path, cf, n, analytic, threads, three_c, &st, &diag);
  if (!T_EQ_INT(st, CS_OK)) {
    fprintf(stderr, "  %s: cs_run_trace: %s\n", label, diag.msg);
    return NULL;
  }
  unsigned long bad = check_run(label, run, cf, n, m, ref, analytic, three_c);
  if (!T_EQ_U64(bad, 0)) fprintf(stderr, "  %s: %lu rows differ\n", label, bad);
  if (keep) return run;
  cs_run_free(run);
  return NULL;
}

/* Run the configs in every mode (analytic off and on, 1 and 2 threads)
** and check each run; the analytic-off run of 1 thread is returned (for
** cross-policy checks), the others freed. */
static cs_run *run_all_modes(const char *what, const char *path, const cs_config *cf, size_t n,
                             const mtrace *m, ref_counts *const *ref) {
  cs_run *keep = NULL;
  char label[200];
  for (int analytic = 0; analytic <= 1; analytic++)
    for (unsigned threads = 1; threads <= 2; threads++) {
      snprintf(label, sizeof label, "%s (analytic %d, threads %u)", what, analytic, threads);
      cs_run *run = run_checked(label, path, cf, n, m, ref, analytic, threads, 1,
                                !analytic && threads == 1);
      if (run) keep = run;
    }
  /* Without the 3C split the misses are the same. */
  snprintf(label, sizeof label, "%s (no 3C)", what);
  run_checked(label, path, cf, n, m, ref, 1, 1, 0, 0);
  return keep;
}

/* ------------------------------------------------------------------------ */
/* 1. Every policy on many geometries                                       */
/* ------------------------------------------------------------------------ */

typedef struct geo {
  uint64_t lines, ways;          /* ways 0: full */
  uint32_t line_nodes;
  int index;
} geo;

/* The geometries: direct mapped to fully associative, 1 to 64 sets, set
** counts that are not powers of two (xor), more ways than the engine scans
** linearly (64, 512, 4096), caches that hold a depth's whole footprint
** or every possible line of the shallow depths, and the one- and two-way
** caches that cachesim answers as LRU under some policies (lru_equal). */
static const geo geos[] = {
  {1, 1, 1, CS_INDEX_LOW},      {1, 0, 8, CS_INDEX_LOW},     {2, 1, 1, CS_INDEX_LOW},
  {2, 2, 1, CS_INDEX_XOR},      {4, 2, 8, CS_INDEX_LOW},     {8, 0, 1, CS_INDEX_LOW},
  {8, 8, 1, CS_INDEX_XOR},      {16, 4, 1, CS_INDEX_LOW},    {16, 4, 1, CS_INDEX_XOR},
  {32, 2, 8, CS_INDEX_XOR},     {64, 1, 1, CS_INDEX_LOW},    {64, 1, 1, CS_INDEX_XOR},
  {64, 8, 1, CS_INDEX_LOW},     {64, 8, 8, CS_INDEX_XOR},    {128, 2, 1, CS_INDEX_LOW},
  {256, 4, 1, CS_INDEX_XOR},    {512, 8, 8, CS_INDEX_LOW},   {12, 3, 1, CS_INDEX_LOW},
  {24, 8, 1, CS_INDEX_XOR},     {40, 4, 8, CS_INDEX_XOR},    {6, 0, 1, CS_INDEX_XOR},
  {128, 64, 1, CS_INDEX_LOW},   {33, 0, 1, CS_INDEX_LOW},    {512, 0, 1, CS_INDEX_LOW},
  {4096, 0, 1, CS_INDEX_LOW},   {4096, 0, 8, CS_INDEX_XOR},  {4096, 64, 1, CS_INDEX_LOW},
  {2048, 32, 8, CS_INDEX_LOW},  {40, 5, 1, CS_INDEX_XOR},    {48, 6, 8, CS_INDEX_LOW},
  {56, 7, 1, CS_INDEX_LOW},     {2, 0, 1, CS_INDEX_LOW},
};
#define NGEOS (sizeof geos / sizeof geos[0])

static int geo_allowed(const cs_policy_ops *p, const geo *g) {
  uint64_t ways = g->ways ? g->ways : g->lines;
  return strcmp(cs_policy_name(p), "plru") || is_pow2(ways);
}

static void set_geo(cs_level_cfg *l, const geo *g, const cs_policy_ops *p, uint64_t seed) {
  cs_level_default(l);
  l->lines = g->lines;
  l->ways = g->ways;
  l->line_nodes = g->line_nodes;
  l->index = g->index;
  l->data_bits = 16 * g->line_nodes;
  l->policy = p;
  l->seed = seed;
}

static void geo_name(char *buf, size_t n, const char *pre, const cs_policy_ops *p, const geo *g) {
  snprintf(buf, n, "%s %s %llux%llu ln%u %s", pre, cs_policy_name(p),
           (unsigned long long)(g->ways ? g->lines / g->ways : 1),
           (unsigned long long)(g->ways ? g->ways : g->lines), (unsigned)g->line_nodes,
           g->index == CS_INDEX_XOR ? "xor" : "low");
}

/* The configs of policy p: for every allowed geometry g, a per-depth
** config whose default is g with one depth overridden by the next allowed
** geometry, and, for every third geometry, a unified config of g.  geo_of
** records which geometry each per-depth config's default has (-1 for the
** unified ones). */
static size_t policy_configs(const cs_policy_ops *p, unsigned depth, cs_config *cf, int *geo_of) {
  size_t n = 0;
  for (size_t gi = 0; gi < NGEOS; gi++) {
    if (!geo_allowed(p, &geos[gi])) continue;
    cs_config *c = &cf[n];
    char name[CS_NAME_MAX + 1];
    geo_name(name, sizeof name, "d", p, &geos[gi]);
    cs_config_init(c, name);
    set_geo(&c->deflt, &geos[gi], p, 1 + gi);
    size_t gj = (gi + 1) % NGEOS;
    while (!geo_allowed(p, &geos[gj])) gj = (gj + 1) % NGEOS;
    set_geo(&c->level[gi % depth], &geos[gj], p, 77 + gi);
    geo_of[n++] = (int)gi;
    if (gi % 3 == 0) {
      c = &cf[n];
      geo_name(name, sizeof name, "u", p, &geos[gi]);
      cs_config_init(c, name);
      c->unified = 1;
      set_geo(&c->unified_cfg, &geos[gi], p, 5 + gi);
      geo_of[n++] = -1;
    }
  }
  for (size_t i = 0; i < n; i++) {
    cs_diag d;
    if (!T_EQ_INT(cs_config_check(&cf[i], depth, &d), CS_OK)) fprintf(stderr, "  %s\n", d.msg);
  }
  return n;
}

#define MAX_CONFIGS (2 * NGEOS)

/* Misses of (config's default geometry, unit, depth) in the analytic-off
** run of each policy, for the OPT bound: misses[policy][geo][unit][depth].
** The per-depth override makes depth gi % depth differ between configs of
** the same default, so only the other depths are compared. */
typedef struct bound {
  uint64_t m[16][NGEOS][8][FMT_MORTON_MAX_DEPTH];
  int have[16][NGEOS];
} bound;

static void record_bound(bound *b, size_t pi, const cs_run *run, const cs_config *cf, size_t n,
                         const int *geo_of) {
  for (size_t i = 0; i < cs_run_result_count(run); i++) {
    const cs_result *r = cs_run_result(run, i);
    if (r->config >= n || geo_of[r->config] < 0 || r->unit < 0 || r->unit >= 8 || r->level < 0)
      continue;
    b->m[pi][geo_of[r->config]][r->unit][r->level] = r->misses;
    b->have[pi][geo_of[r->config]] = 1;
  }
  (void)cf;
}

/* Returns the number of comparisons made. */
static unsigned long check_bound(const bound *b, size_t npol, size_t opt_index, const mtrace *m) {
  unsigned long worse = 0, compared = 0;
  for (size_t gi = 0; gi < NGEOS; gi++) {
    if (!b->have[opt_index][gi]) continue;
    for (size_t pi = 0; pi < npol; pi++) {
      if (pi == opt_index || !b->have[pi][gi]) continue;
      for (unsigned u = 0; u < m->units && u < 8; u++)
        for (unsigned d = 0; d < m->depth; d++) {
          if (d == gi % m->depth) continue;
          compared++;
          if (b->m[opt_index][gi][u][d] > b->m[pi][gi][u][d]) {
            if (worse++ < 10)
              fprintf(stderr, "  OPT worse than %s: geometry %zu unit %u depth %u: %llu > %llu\n",
                      cs_policy_name(cs_policy_at(pi)), gi, u, d,
                      (unsigned long long)b->m[opt_index][gi][u][d],
                      (unsigned long long)b->m[pi][gi][u][d]);
          }
        }
    }
  }
  T_EQ_U64(worse, 0);
  return compared;
}

/* A batch of set-associative LRU configs of 1-node lines and low index,
** every geometry of geos[] that has them, without the 3C split: they share
** one all-associativity pass per depth, fed streams whose runs are not cut
** (run.c, split_uncut), unless analytic decisions are off. */
static void test_lru_batch(const char *kind, const char *path, const mtrace *m) {
  cs_config *cf = calloc(NGEOS, sizeof *cf);
  size_t n = 0;
  for (size_t gi = 0; gi < NGEOS; gi++) {
    if (geos[gi].line_nodes != 1 || geos[gi].index != CS_INDEX_LOW) continue;
    char name[CS_NAME_MAX + 1];
    geo_name(name, sizeof name, "b", cs_policy_find("lru"), &geos[gi]);
    cs_config_init(&cf[n], name);
    set_geo(&cf[n].deflt, &geos[gi], cs_policy_find("lru"), 1);
    n++;
  }
  T_CHECK(n >= 8);
  ref_counts **ref = ref_all(m, cf, n);
  for (int analytic = 0; analytic <= 1; analytic++)
    for (unsigned threads = 1; threads <= 2; threads++) {
      char label[200];
      snprintf(label, sizeof label, "%s trace, LRU batch (analytic %d, threads %u, no 3C)", kind,
               analytic, threads);
      run_checked(label, path, cf, n, m, ref, analytic, threads, 0, 0);
    }
  ref_free(ref, n);
  free(cf);
}

static void test_policies_on(const char *kind, mtrace *m) {
  char path[300];
  if (mt_write(m, kind, "test_cachesim", 1000, path, sizeof path)) return;
  static bound b;
  memset(&b, 0, sizeof b);
  size_t npol = 0, opt_index = SIZE_MAX;
  cs_config *cf = calloc(MAX_CONFIGS, sizeof *cf);
  int geo_of[MAX_CONFIGS];
  for (size_t pi = 0; cs_policy_at(pi); pi++, npol++) {
    const cs_policy_ops *p = cs_policy_at(pi);
    if (!T_CHECK(pi < 16)) break;
    if (!strcmp(cs_policy_name(p), "opt")) opt_index = pi;
    size_t n = policy_configs(p, m->depth, cf, geo_of);
    ref_counts **ref = ref_all(m, cf, n);
    char what[96];
    snprintf(what, sizeof what, "%s trace, policy %s", kind, cs_policy_name(p));
    cs_run *run = run_all_modes(what, path, cf, n, m, ref);
    if (run) record_bound(&b, pi, run, cf, n, geo_of);
    cs_run_free(run);
    /* Each config alone and without the 3C split: its streams feed only
    ** caches, so they are not cut (run.c, split_uncut). */
    for (size_t i = 0; i < n; i++) {
      char label[200];
      snprintf(label, sizeof label, "%s, config %.63s alone (no 3C)", what, cf[i].name);
      run_checked(label, path, &cf[i], 1, m, &ref[i], 1, 1, 0, 0);
    }
    ref_free(ref, n);
  }
  T_CHECK(opt_index != SIZE_MAX);
  if (opt_index != SIZE_MAX) T_CHECK(check_bound(&b, npol, opt_index, m) > 0);
  test_lru_batch(kind, path, m);
  free(cf);
  unlink(path);
}

static void test_policies(void) {
  mtrace *m = gen_random(4, 4, 160);
  test_policies_on("random", m);
  mt_free(m);
  m = gen_octree_g(7, 3, 320, t_rand64);
  test_policies_on("octree", m);
  mt_free(m);
  m = gen_repeats(5, 2, 200);
  test_policies_on("repeats", m);
  mt_free(m);
  /* The analytic runs took every shortcut somewhere (else the agreement
  ** above says nothing about them). */
  T_CHECK(how_seen[CS_HOW_SIMULATED] > 0);
  T_CHECK(how_seen[CS_HOW_FITS] > 0);
  T_CHECK(how_seen[CS_HOW_CURVE] > 0);
}

/* Windows: one big chunk (the writer's largest) whose reads are decoded
** in several windows of whole rays, one ray longer than a window, under
** policies that take the all-associativity pass (LRU), a replay (SRRIP)
** and the whole-chunk backward pass (OPT), against the reference. */
static void test_windows(void) {
  mtrace *m = gen_octree_g(7, 1, 9000, t_rand64);
  for (size_t i = 0; i < 70000; i++) mt_read(m, 0, code_at((unsigned)t_randn(7), t_rand64));
  mt_end_ray(m, 0);
  for (size_t r = 0; r < 2000; r++) {             /* and short rays after it */
    mt_read(m, 0, 1);
    mt_read(m, 0, code_at(1 + (unsigned)t_randn(6), t_rand64));
    mt_end_ray(m, 0);
  }
  T_CHECK(m->n[0] > 2 * 65536);                  /* several windows */
  char path[300];
  if (mt_write(m, "windows", "test_cachesim", FMT_CHUNK_MAX_ACCESSES, path, sizeof path) == 0) {
    fmt_trace_reader *r;
    fmt_error e;
    if (T_EQ_INT(fmt_tr_open(path, &r, &e), FMT_OK)) {
      T_EQ_U64(fmt_tr_chunk_count(r), 1);
      fmt_tr_free(r);
    }
    static const char *const pols[] = {"lru", "srrip", "opt"};
    cs_config *cf = calloc(MAX_CONFIGS + 1, sizeof *cf);
    int geo_of[MAX_CONFIGS];
    for (size_t k = 0; k < sizeof pols / sizeof *pols; k++) {
      size_t n = policy_configs(cs_policy_find(pols[k]), m->depth, cf, geo_of);
      if (!strcmp(pols[k], "opt") && n > 3) n = 3;  /* the reference's OPT is slow */
      ref_counts **ref = ref_all(m, cf, n);
      char what[96];
      snprintf(what, sizeof what, "windows trace, policy %s", pols[k]);
      cs_run_free(run_all_modes(what, path, cf, n, m, ref));
      if (!strcmp(pols[k], "srrip")) {
        /* And with one cache that alone takes more than CS_BLOCK_STATE at
        ** the deepest depth: the runner takes bigger blocks for all. */
        cs_config *bal = &cf[n];
        cs_config_init(bal, "ballast");
        bal->deflt = cf[0].deflt;
        bal->level[m->depth - 1] = cf[0].deflt;
        bal->level[m->depth - 1].lines = 1u << 21;
        bal->level[m->depth - 1].ways = 8;
        bal->level[m->depth - 1].index = CS_INDEX_XOR;
        T_CHECK(cs_cache_state_bytes(&bal->level[m->depth - 1]) > CS_BLOCK_STATE);
        ref_counts **ref2 = ref_all(m, cf, n + 1);
        cs_run *run = run_checked("windows trace, srrip and a 2 Mi-line cache", path, cf, n + 1,
                                  m, ref2, 1, 2, 1, 1);
        int simulated = 0;
        for (size_t i = 0; run && i < cs_run_result_count(run); i++) {
          const cs_result *x = cs_run_result(run, i);
          simulated |= x->config == n && x->level == (int)m->depth - 1 &&
                       x->how == CS_HOW_SIMULATED;
        }
        T_CHECK(simulated);
        cs_run_free(run);
        ref_free(ref2, n + 1);
      }
      /* Any block gives the same rows: one read, fewer reads than a
      ** window, and the whole chunk at once. */
      static const uint32_t blocks[] = {1, 4096, 1u << 20};
      for (size_t b = 0; b < sizeof blocks / sizeof *blocks; b++) {
        run_path_block = blocks[b];
        snprintf(what, sizeof what, "windows trace, policy %s, blocks of %" PRIu32, pols[k],
                 blocks[b]);
        run_checked(what, path, cf, n, m, ref, 1, blocks[b] == 1 ? 1 : 2, 1, 0);
        run_path_block = 0;
      }
      ref_free(ref, n);
    }
    free(cf);
    unlink(path);
  }
  mt_free(m);
}

/* ------------------------------------------------------------------------ */
/* 3. Hand-computed cases                                                   */
/* ------------------------------------------------------------------------ */

/* One unit, one ray per read, depth-1 codes only: the depth-1 misses of a
** fully associative cache of `lines` lines under `policy`. */
static int hand_case(const char *name, const uint64_t *seq, size_t n, const char *policy,
                     uint64_t lines, uint64_t want_misses) {
  mtrace *m = mt_new(2, 1);
  for (size_t i = 0; i < n; i++) { mt_read(m, 0, seq[i]); mt_end_ray(m, 0); }
  char path[300];
  int ok = 0;
  if (mt_write(m, name, "test_cachesim", 1000, path, sizeof path) == 0) {
    cs_config c;
    cs_config_init(&c, name);
    cs_level_default(&c.deflt);
    c.deflt.lines = lines;
    c.deflt.policy = cs_policy_find(policy);
    T_CHECK(c.deflt.policy != NULL);
    ref_counts **ref = ref_all(m, &c, 1);
    /* The reference itself must give the hand-computed number. */
    ok = T_EQ_U64(ref[0][1].misses, want_misses);
    for (int analytic = 0; analytic <= 1; analytic++) {
      cs_status st;
      cs_diag d;
      cs_run *run = run_path(path, &c, 1, analytic, 1, 1, &st, &d);
      if (!T_EQ_INT(st, CS_OK)) continue;
      const cs_result *r = cs_run_result(run, 1);     /* unit 0, depth 1 */
      T_EQ_INT(r->level, 1);
      if (!T_EQ_U64(r->misses, want_misses))
        fprintf(stderr, "  hand case %s (%s, %llu lines): expected %llu misses, got %llu\n",
                name, policy, (unsigned long long)lines, (unsigned long long)want_misses,
                (unsigned long long)r->misses);
      T_EQ_U64(r->hits, n - want_misses);
      cs_run_free(run);
    }
    ref_free(ref, 1);
    unlink(path);
  }
  mt_free(m);
  return ok;
}

static void test_hand(void) {
  /* FIFO, 2 lines, fully associative, the reads 8 9 8 10 8 9 10 11:
  **   8 miss {8}        9 miss {8 9}       8 hit (order unchanged)
  **   10 miss, out 8 (first in) {9 10}     8 miss, out 9 {10 8}
  **   9 miss, out 10 {8 9}                 10 miss, out 8 {9 10}
  **   11 miss, out 9 {10 11}               = 7 misses, 1 hit.
  ** LRU on the same reads:
  **   8 m [8]   9 m [9 8]   8 h [8 9]   10 m, out 9 [10 8]   8 h [8 10]
  **   9 m, out 10 [9 8]   10 m, out 8 [10 9]   11 m, out 9 [11 10]
  **   = 6 misses, 2 hits. */
  static const uint64_t fifo_seq[] = {8, 9, 8, 10, 8, 9, 10, 11};
  hand_case("hand-fifo", fifo_seq, 8, "fifo", 2, 7);
  hand_case("hand-lru", fifo_seq, 8, "lru", 2, 6);

  /* Reads that repeat the line just read.  LIP, 2 lines, 8 9 9 10 9:
  **   8 miss, enters at LRU [8]     9 miss, enters at LRU [8 9]
  **   9 hit: moves to MRU [9 8]     10 miss, out 8 (LRU) [9 10]
  **   9 hit                         = 3 misses.
  ** (Were the second 9 skipped, 9 would stay at the LRU end, 10 would
  ** evict it and the last read would miss: 4.) */
  static const uint64_t lip_seq[] = {8, 9, 9, 10, 9};
  hand_case("hand-lip", lip_seq, 5, "lip", 2, 3);
  /* SRRIP (2-bit RRPV, new lines at 2, hits to 0), 2 lines, 8 8 9 10 8:
  **   8 miss rrpv{8:2}   8 hit {8:0}   9 miss {8:0 9:2}
  **   10 miss: no way at 3, age by 1 {8:1 9:3}, out 9 {8:1 10:2}
  **   8 hit              = 3 misses.
  ** (Were the second 8 skipped: 10 ages {8:3 9:3}, evicts 8, then 8
  ** misses: 4.) */
  static const uint64_t srrip_seq[] = {8, 8, 9, 10, 8};
  hand_case("hand-srrip", srrip_seq, 5, "srrip", 2, 3);
}

/* ------------------------------------------------------------------------ */
/* 4. Golden miss counts                                                    */
/* ------------------------------------------------------------------------ */

static uint64_t golden_state;
static uint64_t golden_rand(void) {
  uint64_t z = (golden_state += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

/* The golden trace: octree-like rays of depth 5, 2 units of 60 rays, from
** a generator with a fixed seed (independent of T_SEED).  Geometry: every
** depth 16 lines in 4 sets of 4 ways, index low, 1-node lines, seed 1.
**
** The numbers below are the misses summed over units and depths (the
** CS_UNIT_ALL total row).  They were obtained once by running the naive
** reference (refsim.c) on this trace (CS_PRINT_GOLDEN=1 prints what the
** reference gives now); the test checks both the reference and the fast
** path against them, so a change to either, to a policy's parameters or
** to the trace generator shows here.  Plausibility: OPT is the lowest,
** and the 16-line caches hold the whole of depths 0 and 1 (9 nodes), so
** every policy is within a few misses of LRU on this small trace.  DRRIP
** equals SRRIP: 4 sets leave no room for a BRRIP leader (drrip.c). */
static const struct { const char *policy; uint64_t misses; } golden[] = {
  {"lru", 333},   {"fifo", 336},  {"random", 336}, {"plru", 335},
  {"bitplru", 342}, {"nru", 335}, {"lip", 342},    {"bip", 344},
  {"srrip", 336}, {"brrip", 345}, {"drrip", 336},  {"opt", 291},
};

static void test_golden(void) {
  golden_state = 0x676f6c64656e2121ull;   /* "golden!!" */
  mtrace *m = gen_octree_g(5, 2, 60, golden_rand);
  char path[300];
  if (mt_write(m, "golden", "test_cachesim", 1000, path, sizeof path)) { mt_free(m); return; }
  size_t npol = 0;
  while (cs_policy_at(npol)) npol++;
  T_EQ_U64(npol, sizeof golden / sizeof golden[0]);     /* a new policy needs its number */
  for (size_t i = 0; i < sizeof golden / sizeof golden[0]; i++) {
    cs_config c;
    cs_config_init(&c, golden[i].policy);
    cs_level_default(&c.deflt);
    c.deflt.lines = 16;
    c.deflt.ways = 4;
    c.deflt.policy = cs_policy_find(golden[i].policy);
    if (!T_CHECK(c.deflt.policy != NULL)) continue;
    ref_counts **ref = ref_all(m, &c, 1);
    uint64_t rm = 0;
    for (unsigned k = 0; k < m->units * m->depth; k++) rm += ref[0][k].misses;
    ref_free(ref, 1);
    if (getenv("CS_PRINT_GOLDEN")) printf("golden %s %llu\n", golden[i].policy, (unsigned long long)rm);
    if (!T_EQ_U64(rm, golden[i].misses))
      fprintf(stderr, "  golden %s: reference gives %llu\n", golden[i].policy, (unsigned long long)rm);
    cs_status st;
    cs_diag d;
    cs_run *run = run_path(path, &c, 1, 0, 1, 1, &st, &d);
    if (!T_EQ_INT(st, CS_OK)) continue;
    const cs_result *t = cs_run_result(run, cs_run_result_count(run) - 1);
    T_EQ_INT(t->unit, CS_UNIT_ALL);
    T_EQ_INT(t->level, CS_LEVEL_TOTAL);
    if (!T_EQ_U64(t->misses, golden[i].misses))
      fprintf(stderr, "  golden %s: fast path gives %llu\n", golden[i].policy,
              (unsigned long long)t->misses);
    cs_run_free(run);
  }
  unlink(path);
  mt_free(m);
}

/* ------------------------------------------------------------------------ */
/* 5. Kinds, presets, mixed configs                                         */
/* ------------------------------------------------------------------------ */

static void test_kinds_presets(void) {
  mtrace *m = gen_octree_g(7, 3, 200, t_rand64);
  char path[300];
  if (mt_write(m, "kinds", "test_cachesim", 1000, path, sizeof path)) { mt_free(m); return; }
  cs_config cf[10];
  size_t n = 0;
  cs_diag d;
  /* bypass everywhere, infinite everywhere (1- and 8-node lines) */
  cs_config_init(&cf[n], "bypass");
  cs_level_default(&cf[n].deflt);
  cf[n++].deflt.kind = CS_KIND_BYPASS;
  cs_config_init(&cf[n], "infinite");
  cs_level_default(&cf[n].deflt);
  cf[n++].deflt.kind = CS_KIND_INFINITE;
  cs_config_init(&cf[n], "infinite8");
  cs_level_default(&cf[n].deflt);
  cf[n].deflt.kind = CS_KIND_INFINITE;
  cf[n++].deflt.line_nodes = 8;
  T_EQ_INT(cs_preset("naive", &cf[n++], &d), CS_OK);
  T_EQ_INT(cs_preset("thesis:64", &cf[n++], &d), CS_OK);
  T_EQ_INT(cs_preset("thesis:4096", &cf[n++], &d), CS_OK);
  /* One config mixing kinds and policies by depth. */
  cs_config *x = &cf[n++];
  cs_config_init(x, "mixed");
  x->level[0].kind = CS_KIND_BYPASS;
  cs_level_default(&x->level[1]);
  x->level[1].kind = CS_KIND_INFINITE;
  x->level[1].line_nodes = 8;
  static const char *const pol[] = {"opt", "random", "drrip", "plru", "lip"};
  for (int k = 0; k < 5; k++) {
    cs_level_default(&x->level[2 + k]);
    x->level[2 + k].lines = 8u << k;
    x->level[2 + k].ways = 2;
    x->level[2 + k].line_nodes = k & 1 ? 8 : 1;
    x->level[2 + k].index = k & 2 ? CS_INDEX_XOR : CS_INDEX_LOW;
    x->level[2 + k].policy = cs_policy_find(pol[k]);
    x->level[2 + k].seed = 1234 + (uint64_t)k;
  }
  /* A unified bypass. */
  cs_config_init(&cf[n], "unified-bypass");
  cf[n].unified = 1;
  cs_level_default(&cf[n].unified_cfg);
  cf[n++].unified_cfg.kind = CS_KIND_BYPASS;
  /* Two real unified caches. */
  cs_config_init(&cf[n], "unified-lru");
  cf[n].unified = 1;
  cs_level_default(&cf[n].unified_cfg);
  cf[n].unified_cfg.lines = 64;
  cf[n++].unified_cfg.ways = 4;
  cs_config_init(&cf[n], "unified-srrip8");
  cf[n].unified = 1;
  cs_level_default(&cf[n].unified_cfg);
  cf[n].unified_cfg.lines = 32;
  cf[n].unified_cfg.ways = 2;
  cf[n].unified_cfg.line_nodes = 8;
  cf[n].unified_cfg.data_bits = 128;
  cf[n].unified_cfg.index = CS_INDEX_XOR;
  cf[n++].unified_cfg.policy = cs_policy_find("srrip");
  for (size_t i = 0; i < n; i++)
    if (!T_EQ_INT(cs_config_check(&cf[i], m->depth, &d), CS_OK)) fprintf(stderr, "  %s\n", d.msg);
  ref_counts **ref = ref_all(m, cf, n);
  cs_run *run = run_all_modes("kinds and presets", path, cf, n, m, ref);
  /* Each config alone: its rows must not depend on the others of its run
  ** (a run of one kind of config takes paths a mixed batch does not). */
  for (size_t i = 0; i < n; i++)
    for (int analytic = 0; analytic <= 1; analytic++) {
      char label[120];
      snprintf(label, sizeof label, "config %.63s alone (analytic %d)", cf[i].name, analytic);
      run_checked(label, path, &cf[i], 1, m, &ref[i], analytic, 1, 1, 0);
    }
  ref_free(ref, n);
  if (run) {
    /* Against the footer directly: bypass misses = reads, infinite misses
    ** = distinct nodes, naive preset OsM reads = all reads. */
    fmt_trace_reader *r;
    fmt_error e;
    if (T_EQ_INT(fmt_tr_open(path, &r, &e), FMT_OK)) {
      for (size_t i = 0; i < cs_run_result_count(run); i++) {
        const cs_result *q = cs_run_result(run, i);
        if (q->unit < 0 || q->level < 0) {
          if (q->config == 3 && q->unit == CS_UNIT_ALL && q->level == CS_LEVEL_TOTAL) {
            T_EQ_U64(q->osm_reads, fmt_tr_total_stats(r)->accesses);
            T_EQ_U64(q->naive_reads, fmt_tr_total_stats(r)->accesses);
          }
          continue;
        }
        const fmt_unit_stats *us = fmt_tr_unit_stats(r, (uint32_t)q->unit);
        if (q->config == 0 || q->config == 3) T_EQ_U64(q->misses, us->level_accesses[q->level]);
        if (q->config == 1) T_EQ_U64(q->misses, us->level_footprint[q->level]);
      }
      fmt_tr_free(r);
    }
    /* The thesis preset: depths 0..3 have 1, 8, 64, 512 lines, which hold
    ** every node there: misses = distinct nodes. */
    size_t per = (m->units + 1) * (m->depth + 1);
    for (unsigned u = 0; u < m->units; u++)
      for (unsigned lv = 0; lv < 4; lv++) {
        const cs_result *q = cs_run_result(run, 4 * per + u * (m->depth + 1) + lv);
        T_EQ_U64(q->misses, q->compulsory);
      }
  }
  cs_run_free(run);
  unlink(path);
  mt_free(m);
}

/* Twins: a (config, level) whose cache an earlier config has on the same
** stream shares that simulation (run.c, plan_level step 6).  The rows
** must still be each config's own (checked against the reference, and the
** size account, which twins may differ in), only caches that are the same
** in every setting that changes the misses may be shared, and --explain
** must say which levels were. */
static void test_twins(void) {
  mtrace *m = gen_octree_g(7, 3, 300, t_rand64);
  char path[300];
  if (mt_write(m, "twins", "test_cachesim", 1000, path, sizeof path)) { mt_free(m); return; }
  enum { A, B, C, D, E, F, G, N };
  cs_config cf[N];
  static const char *const names[N] = {"a", "b", "c", "d", "e", "f", "g"};
  for (int i = 0; i < N; i++) {
    cs_config_init(&cf[i], names[i]);
    cs_level_default(&cf[i].deflt);
    cf[i].deflt.lines = 64;
    cf[i].deflt.ways = 4;
    cf[i].deflt.policy = cs_policy_find("srrip");
    cs_level_default(&cf[i].level[3]);
    cf[i].level[3].lines = 32;
    cf[i].level[3].ways = 2;
    cf[i].level[3].policy = cs_policy_find("opt");
    cs_level_default(&cf[i].level[4]);
    cf[i].level[4].lines = 32;
    cf[i].level[4].ways = 4;
    cf[i].level[4].policy = cs_policy_find("random");
    cf[i].level[4].seed = 3;
  }
  cf[B].level[5] = cf[B].deflt;                  /* b: depth 5 differs */
  cf[B].level[5].lines = 16;
  cf[C].level[4].seed = 4;                       /* c: another random seed */
  cf[D].deflt.tag_bits = 20;                     /* d: only the size account */
  cf[D].level[3].tag_bits = 20;
  cf[D].level[4].tag_bits = 20;
  cf[E].level[3].index = CS_INDEX_XOR;           /* e: another index at 3 */
  cf[F].level[4].line_nodes = 8;                 /* f: 8-node lines at 4 */
  cf[F].level[4].data_bits = 128;
  cf[G].unified = 1;                             /* g: unified */
  cf[G].unified_cfg = cf[G].deflt;
  cs_diag d;
  for (int i = 0; i < N; i++)
    if (!T_EQ_INT(cs_config_check(&cf[i], m->depth, &d), CS_OK)) fprintf(stderr, "  %s\n", d.msg);
  ref_counts **ref = ref_all(m, cf, N);
  cs_run *run = run_checked("twins", path, cf, N, m, ref, 1, 2, 1, 1);
  if (run) {
    /* twin[i][lv]: the config whose cache config i shares at depth lv, or
    ** -1 when it must have its own. */
    int twin[N][8];
    for (int i = 0; i < N; i++)
      for (int lv = 0; lv < 8; lv++) twin[i][lv] = i == A ? -1 : A;
    for (int lv = 0; lv < 8; lv++) twin[G][lv] = -1;
    twin[B][5] = -1;
    twin[C][4] = -1;
    twin[E][3] = -1;
    twin[F][4] = -1;
    unsigned shared = 0, own = 0;
    for (size_t k = 0; k < cs_run_explain_count(run); k++) {
      const cs_explain *e = cs_run_explain(run, k);
      if (e->level < 0 || e->level >= (int)m->depth || e->config >= N) continue;
      const char *said = strstr(e->why, "the same cache as config '");
      int want = twin[e->config][e->level];
      if (e->how != CS_HOW_SIMULATED && e->how != CS_HOW_CURVE) continue; /* decided */
      if (want < 0) {
        own++;
        if (!T_CHECK(said == NULL)) fprintf(stderr, "  config %zu depth %d: %s\n", e->config, e->level, e->why);
      } else {
        char expect[64];
        snprintf(expect, sizeof expect, "the same cache as config '%s'", names[want]);
        shared++;
        if (!T_CHECK(said && !strncmp(said, expect, strlen(expect))))
          fprintf(stderr, "  config %zu depth %d: %s\n", e->config, e->level, e->why);
      }
    }
    /* depths 3..6 are simulated (0..2 fit); 4 levels of b..f minus the 4
    ** that differ */
    if (!T_CHECK(shared >= 16)) fprintf(stderr, "  shared %u own %u\n", shared, own);
    T_CHECK(own >= 8);
  }
  cs_run_free(run);
  /* Without analytic decisions nothing is shared, and the rows agree. */
  run = run_checked("twins (analytic off)", path, cf, N, m, ref, 0, 1, 1, 1);
  if (run)
    for (size_t k = 0; k < cs_run_explain_count(run); k++)
      T_CHECK(strstr(cs_run_explain(run, k)->why, "the same cache") == NULL);
  cs_run_free(run);
  ref_free(ref, N);
  unlink(path);
  mt_free(m);
}

/* ------------------------------------------------------------------------ */
/* 6. Bad traces and impossible geometries                                  */
/* ------------------------------------------------------------------------ */

static int copy_file(const char *from, const char *to, long keep, long flip_at) {
  FILE *f = fopen(from, "rb");
  if (!f) return -1;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  unsigned char *buf = malloc((size_t)n + 1);
  size_t got = fread(buf, 1, (size_t)n, f);
  fclose(f);
  if ((long)got != n) { free(buf); return -1; }
  if (keep < 0 || keep > n) keep = n;
  if (flip_at >= 0 && flip_at < keep) buf[flip_at] ^= 0x5a;
  f = fopen(to, "wb");
  if (!f) { free(buf); return -1; }
  fwrite(buf, 1, (size_t)keep, f);
  fclose(f);
  free(buf);
  return 0;
}

static void test_bad(void) {
  mtrace *m = gen_octree_g(6, 3, 150, t_rand64);
  char path[300], bad[320];
  if (mt_write(m, "good", "test_cachesim", 300, path, sizeof path)) { mt_free(m); return; }
  cs_config c[2];
  cs_diag d;
  T_EQ_INT(cs_preset("thesis:16", &c[0], &d), CS_OK);
  cs_config_init(&c[1], "opt");
  cs_level_default(&c[1].deflt);
  c[1].deflt.lines = 8;
  c[1].deflt.policy = cs_policy_find("opt");   /* OPT reads the trace twice */
  cs_status st;
  cs_run *run = run_path(path, c, 2, 1, 1, 1, &st, &d);
  T_EQ_INT(st, CS_OK);
  cs_run_free(run);

  struct stat sb;
  T_CHECK(stat(path, &sb) == 0);
  snprintf(bad, sizeof bad, "%s/bad.trace", mt_tmpdir);
  /* Truncated: the open (which needs the footer) must fail, at any cut. */
  long cuts[] = {0, 10, (long)sb.st_size / 2, (long)sb.st_size - 1};
  for (size_t i = 0; i < sizeof cuts / sizeof cuts[0]; i++) {
    T_CHECK(copy_file(path, bad, cuts[i], -1) == 0);
    fmt_trace_reader *r = NULL;
    fmt_error e;
    fmt_status fs = fmt_tr_open(bad, &r, &e);
    if (!T_CHECK(fs != FMT_OK)) {
      run = (cs_run *)0x1;
      T_CHECK(cs_run_trace(r, c, 2, NULL, &run, &d) != CS_OK);
      T_CHECK(run == NULL);
      fmt_tr_free(r);
    }
  }
  /* Corrupt: one byte in the middle of a payload of the last unit's middle
  ** chunk (so earlier units' rows were already made) and of the first
  ** chunk.  Open succeeds; the run fails with CS_E_TRACE, with no run. */
  fmt_trace_reader *r;
  fmt_error e;
  if (T_EQ_INT(fmt_tr_open(path, &r, &e), FMT_OK)) {
    size_t first, count;
    fmt_tr_unit_chunks(r, m->units - 1, &first, &count);
    T_CHECK(count > 2);
    const fmt_chunk_info *ci = fmt_tr_chunk(r, first + count / 2);
    long spots[2] = {(long)(ci->offset + ci->size / 2), 0};
    ci = fmt_tr_chunk(r, 0);
    spots[1] = (long)(ci->offset + ci->size / 2);
    fmt_tr_free(r);
    for (int s = 0; s < 2; s++)
      for (int analytic = 0; analytic <= 1; analytic++) {
        T_CHECK(copy_file(path, bad, -1, spots[s]) == 0);
        run = run_path(bad, c, 2, analytic, 2, 1, &st, &d);
        T_EQ_INT(st, CS_E_TRACE);
        T_CHECK(run == NULL);
        if (st == CS_E_TRACE) T_CHECK(d.msg[0] != 0 && !strchr(d.msg, '\n'));
        cs_run_free(run);
      }
  }
  unlink(bad);

  /* Impossible geometries fail before the pass, with no run. */
  cs_config g;
  cs_config_init(&g, "plru3");
  cs_level_default(&g.deflt);
  g.deflt.lines = 12;
  g.deflt.ways = 3;
  g.deflt.policy = cs_policy_find("plru");
  run = run_path(path, &g, 1, 0, 1, 1, &st, &d);
  T_EQ_INT(st, CS_E_GEOMETRY);
  T_CHECK(run == NULL);
  cs_config_init(&g, "unset");
  cs_level_default(&g.level[0]);
  run = run_path(path, &g, 1, 0, 1, 1, &st, &d);
  T_EQ_INT(st, CS_E_LEVEL);
  T_CHECK(run == NULL);
  cs_config_init(&g, "lowsets");
  cs_level_default(&g.deflt);
  g.deflt.lines = 12;
  g.deflt.ways = 4;                               /* 3 sets under index low */
  run = run_path(path, &g, 1, 0, 1, 1, &st, &d);
  T_EQ_INT(st, CS_E_GEOMETRY);
  T_CHECK(run == NULL);
  /* A block beyond the largest chunk is refused, with one line. */
  g.deflt.lines = 16;
  run_path_block = FMT_CHUNK_MAX_ACCESSES + 1;
  run = run_path(path, &g, 1, 0, 1, 1, &st, &d);
  run_path_block = 0;
  T_EQ_INT(st, CS_E_VALUE);
  T_CHECK(run == NULL && d.msg[0] && !strchr(d.msg, '\n'));
  unlink(path);
  mt_free(m);
}

/* ------------------------------------------------------------------------ */

int main(void) {
  const char *base = getenv("TMPDIR");
  snprintf(mt_tmpdir, sizeof mt_tmpdir, "%s/test_cachesim.XXXXXX", base ? base : "/tmp");
  if (!mkdtemp(mt_tmpdir)) { perror("mkdtemp"); return 1; }
  test_hand();
  test_golden();
  test_kinds_presets();
  test_twins();
  test_bad();
  test_policies();
  test_windows();
  rmdir(mt_tmpdir);
  return t_done();
}
