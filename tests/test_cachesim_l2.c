/*
** test_cachesim_l2.c: the shared L2 of cachesim (cachesim/run.c, "The
** shared L2") against the naive reference's L2 model (refsim.h,
** ref_config_l2).
**
** The model: every unit has private caches; the L2 behind them is fed with
** their misses round-robin by ray (ray 0 of unit 0, ray 0 of unit 1, ...,
** then ray 1 of each unit, a unit whose rays are done dropping out).  Each
** case writes a trace through the formats codec, with 1000-read chunks so
** that units cross chunk boundaries at different rounds, runs
** cs_run_trace() and compares every row with the reference, which replays
** the same reads one at a time in the same order:
**
**   - per unit: the private rows (the reference's per-cache counts and
**     3C), the L2 row (requests = private misses, hits, misses), and the
**     total row (hits = private hits + L2 hits, OsM reads = L2 misses, no
**     3C, bytes of the private caches);
**   - all units: the private rows summed, the L2 row summed with the L2's
**     own 3C split (compulsory = distinct lines of all requests, capacity
**     and conflict against a fully associative LRU of the L2's size over
**     the same requests), and the total row (bytes: the units' private
**     caches plus the L2).
**
** The cases, in the order main() runs them:
**
**   1. A hand-computed case (2 units, 3 rays each, one of them empty).
**   2. Two traces (octree-like rays over one shared scene, and reads drawn
**      from a small shared pool) of 6 units with different ray counts: one
**      unit with no rays, one with only empty rays, empty rays among the
**      others.  Private policies lru, fifo, srrip, plru, random, per-depth
**      (with bypass and infinite depths mixed in) and unified; L2s of
**      every non-OPT policy and many geometries, 1- and 8-node lines,
**      bypass and infinite; a config without L2 in the same batch.
**      Analytic decisions off and on, 1 and 2 threads, and without 3C.
**      Then the same reads with each unit's rays fused into one ray: the
**      rows must follow the reference again, and differ from the
**      round-robin ones somewhere (so the order of the model is what the
**      agreement checks).
**   3. One unit: its L2 rows equal the reference's one cache over the
**      unit's private misses (ref_unit_misses, ref_level), and a unified
**      cache of the L2's settings run over a trace of those misses, in
**      order, alone and after a per-depth config.
**   4. OPT anywhere in a config with an L2 is refused with CS_E_LIMIT.
*/
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cs.h"
#include "fmt.h"
#include "refsim.h"
#include "t.h"
#include "cs_mtrace.h"

/* ------------------------------------------------------------------------ */
/* Traces in memory                                                         */
/* ------------------------------------------------------------------------ */

/* The same reads with each unit's rays fused into one ray (an empty unit
** keeps no ray): round-robin by ray becomes unit after unit. */
static mtrace *mt_fused(const mtrace *m) {
  mtrace *f = mt_new(m->depth, m->units);
  for (unsigned u = 0; u < m->units; u++) {
    for (size_t i = 0; i < m->n[u]; i++) mt_read(f, u, m->codes[u][i]);
    if (m->nrays[u]) mt_end_ray(f, u);
  }
  return f;
}

/* Octree-like rays over one scene shared by every unit: child o of node p
** exists when a hash of (p, o) says so (about 3 in 8, at least one).  A ray
** descends from the root to depth D-1, then pops back to an ancestor and
** descends again 0..2 times; the next ray of the unit keeps a random
** prefix of the last path.  One ray in 8 is empty.  Unit u traces
** rays[u] rays. */
static mtrace *gen_octree(unsigned D, unsigned units, const size_t *rays) {
  mtrace *m = mt_new(D, units);
  for (unsigned u = 0; u < units; u++) {
    uint64_t path[FMT_MORTON_MAX_DEPTH];
    path[0] = 1;
    for (unsigned d = 1; d < D; d++) path[d] = pick_child(path[d - 1], t_rand64);
    for (size_t r = 0; r < rays[u]; r++) {
      if (t_randn(8) == 0) { mt_end_ray(m, u); continue; }
      unsigned keep = 1 + (unsigned)t_randn(D - 1);
      for (unsigned d = keep; d < D; d++) path[d] = pick_child(path[d - 1], t_rand64);
      for (unsigned d = 0; d < D; d++) mt_read(m, u, path[d]);
      unsigned more = (unsigned)t_randn(3);
      for (unsigned k = 0; k < more; k++) {
        unsigned pop = (unsigned)t_randn(D - 1);
        mt_read(m, u, path[pop]);
        for (unsigned d = pop + 1; d < D; d++) {
          path[d] = pick_child(path[d - 1], t_rand64);
          mt_read(m, u, path[d]);
        }
      }
      mt_end_ray(m, u);
    }
  }
  return m;
}

/* Reads drawn from a pool of 12 codes per depth shared by every unit, in
** rays of 0..12 reads (so rays are empty one time in 13), depths mixed:
** the units' misses meet in the L2 all the time. */
static mtrace *gen_pool(unsigned D, unsigned units, const size_t *rays) {
  mtrace *m = mt_new(D, units);
  uint64_t pool[FMT_MORTON_MAX_DEPTH][12];
  for (unsigned d = 0; d < D; d++)
    for (int i = 0; i < 12; i++)
      pool[d][i] = (1ull << (3 * d)) | (d ? t_rand64() & ((1ull << (3 * d)) - 1) : 0);
  for (unsigned u = 0; u < units; u++)
    for (size_t r = 0; r < rays[u]; r++) {
      size_t len = t_randn(13);
      for (size_t i = 0; i < len; i++) mt_read(m, u, pool[t_randn(D)][t_randn(12)]);
      mt_end_ray(m, u);
    }
  return m;
}

/* ------------------------------------------------------------------------ */
/* Runs and their checks                                                    */
/* ------------------------------------------------------------------------ */

static unsigned nlevels(const cs_config *c, unsigned depth) { return c->unified ? 1 : depth; }

static const cs_level_cfg *level_of(const cs_config *c, unsigned lv) {
  if (c->unified) return &c->unified_cfg;
  return c->level[lv].kind != CS_KIND_UNSET ? &c->level[lv] : &c->deflt;
}

static double bytes_of(const cs_level_cfg *l) {
  return l->kind == CS_KIND_CACHE ? (double)l->lines * (l->tag_bits + l->data_bits) / 8.0 : 0.0;
}

/* OsM bytes per line read from level l (bypass reads single nodes). */
static uint64_t line_bytes(const cs_level_cfg *l) {
  return l->kind != CS_KIND_BYPASS && l->line_nodes == 8 ? 16 : 2;
}

/* The reference of one config: l1[units * nlevels], and l2[units + 1]
** when the config has an L2. */
typedef struct cref {
  ref_counts *l1, *l2;
  int ok;
} cref;

static cref *ref_all(const mtrace *m, const cs_config *cf, size_t n) {
  cref *ref = calloc(n, sizeof *ref);
  ref_trace_rays t = mt_ref(m);
  for (size_t ci = 0; ci < n; ci++) {
    ref[ci].l1 = calloc((size_t)m->units * nlevels(&cf[ci], m->depth), sizeof *ref[ci].l1);
    if (cf[ci].has_l2) {
      ref[ci].l2 = calloc(m->units + 1, sizeof *ref[ci].l2);
      ref[ci].ok = ref_config_l2(&cf[ci], &t, ref[ci].l1, ref[ci].l2) == 0;
    } else {
      ref[ci].ok = ref_config(&cf[ci], &t.t, ref[ci].l1) == 0;
    }
    if (!T_CHECK(ref[ci].ok)) fprintf(stderr, "  reference cannot run config '%s'\n", cf[ci].name);
  }
  return ref;
}
static void ref_free(cref *ref, size_t n) {
  for (size_t ci = 0; ci < n; ci++) { free(ref[ci].l1); free(ref[ci].l2); }
  free(ref);
}

static unsigned long mismatches;    /* printed so far (the first few only) */

static int field_ok(const char *what, const char *cname, int unit, int level, const char *field,
                    int64_t want, int64_t got) {
  if (want == got) return 1;
  if (mismatches++ < 8)
    fprintf(stderr, "  %s: config '%s' unit %d level %d: %s expected %lld got %lld\n", what,
            cname, unit, level, field, (long long)want, (long long)got);
  return 0;
}
#define F(field, want, got) (ok &= field_ok(what, c->name, unit, level, field, \
                                            (int64_t)(want), (int64_t)(got)))

/* Check a run against the reference.  Per config, for each unit and then
** for all units: the private rows, the L2 row (configs with an L2), the
** total row.
**   1. the row's identity (config, unit, level) and hits + misses;
**   2. private rows: the reference's counts (all units: their sums), 3C
**      when known (required with three_c, except a unified bypass),
**      bytes;
**   3. L2 rows: requests, hits, misses, OsM reads and bytes; the all-units
**      row's 3C split and the L2's bytes;
**   4. total rows: reads, hits of both levels, OsM reads of the last
**      level, no 3C with an L2, bytes.
** Returns the number of rows that failed. */
static unsigned long check_run(const char *what, const cs_run *run, const cs_config *cf,
                               size_t n, const mtrace *m, const cref *ref, int three_c) {
  unsigned long bad = 0;
  const unsigned K = m->units;
  size_t want_rows = 0, k = 0;
  mismatches = 0;
  for (size_t ci = 0; ci < n; ci++)
    want_rows += (K + 1) * (nlevels(&cf[ci], m->depth) + 1 + (cf[ci].has_l2 ? 1 : 0));
  if (!T_EQ_U64(cs_run_result_count(run), want_rows)) return 1;
  for (size_t ci = 0; ci < n; ci++) {
    const cs_config *c = &cf[ci];
    const unsigned nl = nlevels(c, m->depth);
    const int l2 = c->has_l2;
    if (!ref[ci].ok) { bad++; k += (K + 1) * (nl + 1 + (size_t)l2); continue; }
    double unit_bytes = 0;
    for (unsigned li = 0; li < nl; li++) unit_bytes += bytes_of(level_of(c, li));
    for (unsigned ui = 0; ui <= K; ui++) {
      const int unit = ui == K ? CS_UNIT_ALL : (int)ui;
      const unsigned lo = ui == K ? 0 : ui, hi = ui == K ? K : ui + 1;  /* units summed */
      uint64_t l1_acc = 0, l1_hits = 0, l1_miss = 0;
      for (unsigned li = 0; li < nl + 1 + (unsigned)l2; li++, k++) {
        const cs_result *r = cs_run_result(run, k);
        const int is_l2 = l2 && li == nl, is_total = li == nl + (unsigned)l2;
        const int level = is_total ? CS_LEVEL_TOTAL : is_l2 ? CS_LEVEL_L2
                        : c->unified ? CS_LEVEL_UNIFIED : (int)li;
        int ok = 1;
        F("row config", ci, r->config);                                   /* 1 */
        F("row unit", unit, r->unit);
        F("row level", level, r->level);
        if (!ok) { bad++; continue; }
        F("hits + misses", r->accesses, r->hits + r->misses);
        F("naive_reads", r->accesses, r->naive_reads);
        if (r->three_c) F("3C sum", r->misses, (int64_t)r->compulsory + r->capacity + r->conflict);
        if (!is_l2 && !is_total) {                                        /* 2 */
          const cs_level_cfg *l = level_of(c, li);
          ref_counts s;
          memset(&s, 0, sizeof s);
          for (unsigned u = lo; u < hi; u++) {
            const ref_counts *q = &ref[ci].l1[(size_t)u * nl + li];
            s.accesses += q->accesses; s.hits += q->hits; s.misses += q->misses;
            s.compulsory += q->compulsory; s.fa_misses += q->fa_misses;
          }
          F("accesses", s.accesses, r->accesses);
          F("hits", s.hits, r->hits);
          F("misses", s.misses, r->misses);
          F("osm_reads", r->misses, r->osm_reads);
          if (three_c && !(c->unified && l->kind == CS_KIND_BYPASS)) F("three_c", 1, r->three_c);
          if (r->three_c) {
            F("compulsory", s.compulsory, r->compulsory);
            F("capacity", (int64_t)s.fa_misses - (int64_t)s.compulsory, r->capacity);
            F("conflict", (int64_t)s.misses - (int64_t)s.fa_misses, r->conflict);
          }
          F("cache_bytes", bytes_of(l) * (hi - lo), r->cache_bytes);
          F("osm_bytes", s.misses * line_bytes(l), r->osm_bytes);
          l1_acc += s.accesses;
          l1_hits += s.hits;
          l1_miss += s.misses;
        } else if (is_l2) {                                               /* 3 */
          uint64_t acc = 0, hits = 0, miss = 0;
          for (unsigned u = lo; u < hi; u++) {
            acc += ref[ci].l2[u].accesses;
            hits += ref[ci].l2[u].hits;
            miss += ref[ci].l2[u].misses;
          }
          F("l2 accesses = private misses", l1_miss, r->accesses);
          F("l2 accesses", acc, r->accesses);
          F("l2 hits", hits, r->hits);
          F("l2 misses", miss, r->misses);
          F("l2 osm_reads", miss, r->osm_reads);
          F("l2 osm_bytes", miss * line_bytes(&c->l2), r->osm_bytes);
          if (unit == CS_UNIT_ALL) {
            const ref_counts *a = &ref[ci].l2[K];
            F("l2 all = the L2 over every request", a->accesses, acc);
            F("l2 all hits = the L2's", a->hits, hits);
            /* Without the 3C split (--no-3c) the L2 skips its stack
            ** distances too. */
            F("l2 three_c", three_c, r->three_c);
            if (three_c) {
              F("l2 compulsory", a->compulsory, r->compulsory);
              F("l2 capacity", (int64_t)a->fa_misses - (int64_t)a->compulsory, r->capacity);
              F("l2 conflict", (int64_t)a->misses - (int64_t)a->fa_misses, r->conflict);
            }
            F("l2 cache_bytes", bytes_of(&c->l2), r->cache_bytes);
          }
        } else {                                                          /* 4 */
          uint64_t l2_hits = 0, l2_miss = 0;
          for (unsigned u = lo; l2 && u < hi; u++) {
            l2_hits += ref[ci].l2[u].hits;
            l2_miss += ref[ci].l2[u].misses;
          }
          F("total accesses", l1_acc, r->accesses);
          F("total hits", l1_hits + l2_hits, r->hits);
          F("total osm_reads", l2 ? l2_miss : l1_miss, r->osm_reads);
          if (l2) {
            F("total three_c", 0, r->three_c);
            F("total osm_bytes", l2_miss * line_bytes(&c->l2), r->osm_bytes);
          }
          double want_bytes = unit_bytes * (hi - lo) + (l2 && unit == CS_UNIT_ALL ? bytes_of(&c->l2) : 0);
          F("total cache_bytes", want_bytes, r->cache_bytes);
        }
        if (!ok) bad++;
      }
    }
  }
  return bad;
}

/* Run and check in every mode: analytic off and on, 1 and 2 threads, with
** the 3C split, then once without it. */
static void run_all_modes(const char *what, const char *path, const cs_config *cf, size_t n,
                          const mtrace *m, const cref *ref) {
  for (int mode = 0; mode < 5; mode++) {
    int analytic = mode & 1, three_c = mode < 4;
    unsigned threads = mode < 4 ? 1 + (unsigned)(mode >> 1) : 2;
    cs_status st;
    cs_diag diag;
    cs_run *run = run_path(path, cf, n, analytic, threads, three_c, &st, &diag);
    if (!T_EQ_INT(st, CS_OK)) {
      fprintf(stderr, "  %s: cs_run_trace: %s\n", what, diag.msg);
      continue;
    }
    char label[200];
    snprintf(label, sizeof label, "%s (analytic %d, threads %u, 3C %d)", what, analytic,
             threads, three_c);
    unsigned long bad = check_run(label, run, cf, n, m, ref, three_c);
    if (!T_EQ_U64(bad, 0)) fprintf(stderr, "  %s: %lu rows differ\n", label, bad);
    cs_run_free(run);
  }
}

/* ------------------------------------------------------------------------ */
/* 1. A hand-computed case                                                  */
/* ------------------------------------------------------------------------ */

/* Depth 2, depth-1 codes only.  Private caches: one line per depth, LRU.
** L2: 2 lines direct mapped (2 sets of 1 way, set = line mod 2: 8 and 10
** in set 0, 9 and 11 in set 1), LRU.
**   unit 0: ray 0 [8 9]     ray 1 [8]   ray 2 [9 10]
**   unit 1: ray 0 [10 10]   ray 1 []    ray 2 [11 8]
** Round-robin by ray: u0r0 u1r0 u0r1 u1r1 u0r2 u1r2.
**   u0r0: 8 miss, 9 miss (evicts 8)   -> L2 gets 8, 9 from u0
**   u1r0: 10 miss, 10 hit             -> L2 gets 10 from u1
**   u0r1: 8 miss (evicts 9)           -> L2 gets 8 from u0
**   u1r1: nothing
**   u0r2: 9 miss, 10 miss             -> L2 gets 9, 10 from u0
**   u1r2: 11 miss, 8 miss             -> L2 gets 11, 8 from u1
** The L2 over 8 9 10 8 9 10 11 8:
**   8 miss s0={8}    9 miss s1={9}    10 miss s0={10}   8 miss s0={8}
**   9 hit            10 miss s0={10}  11 miss s1={11}   8 miss s0={8}
** Unit 0 sent 8 9 8 9 10: 5 requests, 1 hit (the second 9), 4 misses.
** Unit 1 sent 10 11 8: 3 requests, no hit, 3 misses.
** All: 8 requests, 1 hit, 7 misses; 4 distinct lines (compulsory 4); a
** fully associative LRU of 2 lines over the same requests:
**   8 m [8]  9 m [9 8]  10 m [10 9]  8 m [8 10]  9 m [9 8]  10 m [10 9]
**   11 m [11 10]  8 m [8 11]: 8 misses, so capacity 4, conflict 7 - 8 = -1.
** Totals: unit 0 reads 5, private hits 0, L2 hits 1: hits 1, OsM reads 4;
** unit 1 reads 4, private hits 1, L2 hits 0: hits 1, OsM reads 3; all:
** reads 9, hits 2, OsM reads 7.
** Unit after unit instead, the L2 would get 8 9 8 9 10, then 10 11 8, and
** hit 8, 9 (unit 0) and 10 (unit 1): the interleaving is what evicts
** unit 0's 8 (unit 1's 10 comes between). */
static void test_hand(void) {
  mtrace *m = mt_new(2, 2);
  static const uint64_t u0[3][2] = {{8, 9}, {8, 0}, {9, 10}}, u1[3][2] = {{10, 10}, {0, 0}, {11, 8}};
  static const unsigned len0[3] = {2, 1, 2}, len1[3] = {2, 0, 2};
  for (int r = 0; r < 3; r++) {
    for (unsigned i = 0; i < len0[r]; i++) mt_read(m, 0, u0[r][i]);
    mt_end_ray(m, 0);
    for (unsigned i = 0; i < len1[r]; i++) mt_read(m, 1, u1[r][i]);
    mt_end_ray(m, 1);
  }
  cs_config c;
  cs_config_init(&c, "hand-l2");
  cs_level_default(&c.deflt);                    /* 1 line, LRU */
  c.has_l2 = 1;
  cs_level_default(&c.l2);
  c.l2.lines = 2;
  c.l2.ways = 1;
  /* The reference gives the hand-computed numbers. */
  cref *ref = ref_all(m, &c, 1);
  if (ref[0].ok) {
    const ref_counts *q = ref[0].l2;
    T_EQ_U64(q[0].accesses, 5); T_EQ_U64(q[0].hits, 1);
    T_EQ_U64(q[1].accesses, 3); T_EQ_U64(q[1].hits, 0);
    T_EQ_U64(q[2].accesses, 8); T_EQ_U64(q[2].hits, 1);
    T_EQ_U64(q[2].compulsory, 4); T_EQ_U64(q[2].fa_misses, 8);
    T_EQ_U64(ref[0].l1[0 * 2 + 1].hits, 0);
    T_EQ_U64(ref[0].l1[1 * 2 + 1].hits, 1);
  }
  char path[300];
  if (mt_write(m, "hand", "test_cachesim_l2", 1000, path, sizeof path) == 0) {
    run_all_modes("hand", path, &c, 1, m, ref);
    /* And cs_run_trace gives them too (row layout: per unit depths 0, 1,
    ** l2, total; then all). */
    cs_status st;
    cs_diag d;
    cs_run *run = run_path(path, &c, 1, 1, 1, 1, &st, &d);
    if (T_EQ_INT(st, CS_OK) && T_EQ_U64(cs_run_result_count(run), 12)) {
      const cs_result *u0l2 = cs_run_result(run, 2), *u0t = cs_run_result(run, 3);
      const cs_result *u1l2 = cs_run_result(run, 6), *u1t = cs_run_result(run, 7);
      const cs_result *al2 = cs_run_result(run, 10), *at = cs_run_result(run, 11);
      T_EQ_INT(u0l2->level, CS_LEVEL_L2);
      T_EQ_U64(u0l2->accesses, 5); T_EQ_U64(u0l2->hits, 1); T_EQ_U64(u0l2->misses, 4);
      T_EQ_U64(u1l2->accesses, 3); T_EQ_U64(u1l2->hits, 0); T_EQ_U64(u1l2->misses, 3);
      T_EQ_INT(al2->unit, CS_UNIT_ALL);
      T_EQ_U64(al2->accesses, 8); T_EQ_U64(al2->hits, 1); T_EQ_U64(al2->misses, 7);
      T_EQ_U64(al2->compulsory, 4); T_EQ_INT(al2->capacity, 4); T_EQ_INT(al2->conflict, -1);
      T_EQ_INT(u0t->level, CS_LEVEL_TOTAL);
      T_EQ_U64(u0t->accesses, 5); T_EQ_U64(u0t->hits, 1); T_EQ_U64(u0t->osm_reads, 4);
      T_EQ_U64(u1t->accesses, 4); T_EQ_U64(u1t->hits, 1); T_EQ_U64(u1t->osm_reads, 3);
      T_EQ_U64(at->accesses, 9); T_EQ_U64(at->hits, 2); T_EQ_U64(at->osm_reads, 7);
      T_EQ_INT(at->three_c, 0);
      /* 2 depths of 1 line of 48 bits, twice, plus the L2's 2 lines. */
      T_EQ_U64((uint64_t)at->cache_bytes, 2 * 2 * 6 + 2 * 6);
    }
    cs_run_free(run);
    unlink(path);
  }
  ref_free(ref, 1);
  mt_free(m);
}

/* ------------------------------------------------------------------------ */
/* 2. Policies, geometries, kinds                                           */
/* ------------------------------------------------------------------------ */

static void set_cache(cs_level_cfg *l, const char *policy, uint64_t lines, uint64_t ways,
                      uint32_t line_nodes, int index, uint64_t seed) {
  cs_level_default(l);
  l->lines = lines;
  l->ways = ways;
  l->line_nodes = line_nodes;
  l->data_bits = 16 * line_nodes;
  l->index = index;
  l->policy = cs_policy_find(policy);
  l->seed = seed;
  T_CHECK(l->policy != NULL);
}

/* The L2s: every non-OPT policy, fully associative to direct mapped, a
** set count that is not a power of two (xor), DRRIP with enough sets for
** its leaders, one that holds everything, 1- and 8-node lines, bypass and
** infinite. */
typedef struct l2geo {
  const char *policy;            /* NULL: kind below */
  uint64_t lines, ways;
  uint32_t line_nodes;
  int index;
  int kind;
} l2geo;
static const l2geo l2s[] = {
  {"lru", 16, 0, 1, CS_INDEX_LOW, 0},     {"lru", 64, 4, 8, CS_INDEX_LOW, 0},
  {"srrip", 32, 2, 1, CS_INDEX_XOR, 0},   {"plru", 128, 8, 1, CS_INDEX_LOW, 0},
  {"fifo", 24, 8, 1, CS_INDEX_XOR, 0},    {"random", 64, 2, 8, CS_INDEX_XOR, 0},
  {"drrip", 2048, 4, 1, CS_INDEX_LOW, 0}, {"nru", 16, 4, 1, CS_INDEX_LOW, 0},
  {"bitplru", 32, 8, 8, CS_INDEX_LOW, 0}, {"lip", 8, 0, 1, CS_INDEX_LOW, 0},
  {"bip", 64, 8, 1, CS_INDEX_XOR, 0},     {"brrip", 32, 4, 1, CS_INDEX_LOW, 0},
  {"lru", 4096, 0, 1, CS_INDEX_LOW, 0},   {"lru", 256, 1, 1, CS_INDEX_LOW, 0},
  {"fifo", 12, 3, 8, CS_INDEX_XOR, 0},
  {NULL, 0, 0, 1, 0, CS_KIND_BYPASS},     {NULL, 0, 0, 1, 0, CS_KIND_INFINITE},
  {NULL, 0, 0, 8, 0, CS_KIND_INFINITE},
};
#define NL2 (sizeof l2s / sizeof l2s[0])

/* The private caches of policy p, shape s (0..5):
**   0  per depth: 16 lines of 4 ways; depth 0 bypassed, depth 1 infinite,
**      depth 3 64 lines of 8 ways, 8-node lines, xor;
**   1  per depth: 8 lines fully associative; depth 2 infinite with 8-node
**      lines, depth 4 bypassed;
**   2  unified: 64 lines of 4 ways, xor;
**   3  unified: 32 lines of 2 ways, 8-node lines;
**   4  per depth: 4 lines direct mapped; depth 1 2 ways;
**   5  every depth bypassed (the L2 sees every read). */
#define NSHAPES 6
static void set_private(cs_config *c, const char *p, int s, uint64_t seed) {
  switch (s) {
  case 0:
    set_cache(&c->deflt, p, 16, 4, 1, CS_INDEX_LOW, seed);
    cs_level_default(&c->level[0]);
    c->level[0].kind = CS_KIND_BYPASS;
    cs_level_default(&c->level[1]);
    c->level[1].kind = CS_KIND_INFINITE;
    set_cache(&c->level[3], p, 64, 8, 8, CS_INDEX_XOR, seed + 1);
    break;
  case 1:
    set_cache(&c->deflt, p, 8, 0, 1, CS_INDEX_LOW, seed);
    cs_level_default(&c->level[2]);
    c->level[2].kind = CS_KIND_INFINITE;
    c->level[2].line_nodes = 8;
    cs_level_default(&c->level[4]);
    c->level[4].kind = CS_KIND_BYPASS;
    break;
  case 2:
    c->unified = 1;
    set_cache(&c->unified_cfg, p, 64, 4, 1, CS_INDEX_XOR, seed);
    break;
  case 3:
    c->unified = 1;
    set_cache(&c->unified_cfg, p, 32, 2, 8, CS_INDEX_LOW, seed);
    break;
  case 4:
    set_cache(&c->deflt, p, 4, 1, 1, CS_INDEX_LOW, seed);
    set_cache(&c->level[1], p, 4, 2, 1, CS_INDEX_LOW, seed + 1);
    break;
  default:
    cs_level_default(&c->deflt);
    c->deflt.kind = CS_KIND_BYPASS;
    break;
  }
}

static void set_l2(cs_config *c, const l2geo *g, uint64_t seed) {
  c->has_l2 = 1;
  if (g->policy) {
    set_cache(&c->l2, g->policy, g->lines, g->ways, g->line_nodes, g->index, seed);
  } else {
    cs_level_default(&c->l2);
    c->l2.kind = g->kind;
    c->l2.line_nodes = g->line_nodes;
  }
}

/* The batch: for each private policy and each L2, one config (shapes
** cycling), then one config without an L2. */
static size_t make_configs(unsigned depth, cs_config *cf) {
  static const char *const pol[] = {"lru", "fifo", "srrip", "plru", "random"};
  size_t n = 0;
  for (size_t pi = 0; pi < 5; pi++)
    for (size_t gi = 0; gi < NL2; gi++) {
      cs_config *c = &cf[n++];
      char name[CS_NAME_MAX + 1];
      int s = (int)((gi + pi) % NSHAPES);
      snprintf(name, sizeof name, "%s-s%d-l2#%zu", pol[pi], s, gi);
      cs_config_init(c, name);
      set_private(c, pol[pi], s, 3 + gi);
      set_l2(c, &l2s[gi], 11 + pi);
    }
  cs_config_init(&cf[n], "no-l2");
  set_private(&cf[n++], "lru", 0, 1);
  for (size_t i = 0; i < n; i++) {
    cs_diag d;
    if (!T_EQ_INT(cs_config_check(&cf[i], depth, &d), CS_OK)) fprintf(stderr, "  %s\n", d.msg);
  }
  return n;
}
#define MAX_CONFIGS (5 * NL2 + 1)

/* Configs whose L2 rows differ between two references. */
static size_t l2_differs(const cref *a, const cref *b, const cs_config *cf, size_t n,
                         unsigned units) {
  size_t differ = 0;
  for (size_t ci = 0; ci < n; ci++) {
    if (!cf[ci].has_l2 || !a[ci].ok || !b[ci].ok) continue;
    for (unsigned u = 0; u <= units; u++)
      if (a[ci].l2[u].hits != b[ci].l2[u].hits) { differ++; break; }
  }
  return differ;
}

static void test_batch(const char *kind, mtrace *m) {
  cs_config *cf = calloc(MAX_CONFIGS, sizeof *cf);
  size_t n = make_configs(m->depth, cf);
  char path[300], what[120];
  /* Units of several chunks, which end at different rounds. */
  unsigned multi = 0;
  for (unsigned u = 0; u < m->units; u++) multi += m->n[u] > 2000;
  T_CHECK(multi >= 2);
  cref *ref = ref_all(m, cf, n);
  if (mt_write(m, kind, "test_cachesim_l2", 1000, path, sizeof path) == 0) {
    snprintf(what, sizeof what, "%s trace", kind);
    run_all_modes(what, path, cf, n, m, ref);
    unlink(path);
  }
  /* Each unit's rays fused into one: unit after unit. */
  mtrace *f = mt_fused(m);
  cref *fref = ref_all(f, cf, n);
  if (mt_write(f, "fused", "test_cachesim_l2", 1000, path, sizeof path) == 0) {
    snprintf(what, sizeof what, "%s trace, rays fused", kind);
    run_all_modes(what, path, cf, n, f, fref);
    unlink(path);
  }
  size_t differ = l2_differs(ref, fref, cf, n, m->units);
  if (!T_CHECK(differ > 0)) fprintf(stderr, "  %s: the order of rays changed no L2\n", kind);
  ref_free(fref, n);
  mt_free(f);
  ref_free(ref, n);
  free(cf);
}

static void test_batches(void) {
  /* Different ray counts; one unit traces nothing (2, then 1), unit 4 only
  ** empty rays. */
  static const size_t rays[6] = {420, 150, 0, 300, 0, 57};
  mtrace *m = gen_octree(7, 6, rays);
  for (int i = 0; i < 9; i++) mt_end_ray(m, 4);
  test_batch("octree", m);
  mt_free(m);
  static const size_t prays[6] = {900, 0, 400, 250, 0, 610};
  m = gen_pool(4, 6, prays);
  for (int i = 0; i < 30; i++) mt_end_ray(m, 4);
  test_batch("pool", m);
  mt_free(m);
}

/* ------------------------------------------------------------------------ */
/* 3. One unit: an L2 fed with the unit's misses in order                   */
/* ------------------------------------------------------------------------ */

/* Row of (config, unit, level) in run, or NULL. */
static const cs_result *find_row(const cs_run *run, size_t config, int unit, int level) {
  for (size_t i = 0; i < cs_run_result_count(run); i++) {
    const cs_result *r = cs_run_result(run, i);
    if (r->config == config && r->unit == unit && r->level == level) return r;
  }
  return NULL;
}

static void test_one_unit(void) {
  static const size_t rays[1] = {700};
  mtrace *m = gen_octree(6, 1, rays);
  char path[300], mpath[300];
  if (mt_write(m, "one", "test_cachesim_l2", 1000, path, sizeof path)) { mt_free(m); return; }
  static const struct { const char *policy; int shape; size_t l2; } cases[] = {
    {"lru", 0, 1}, {"srrip", 2, 2}, {"fifo", 1, 6}, {"random", 4, 5}, {"plru", 3, 3},
    {"lru", 5, 0}, {"lru", 4, 14},
  };
  ref_trace_rays tr = mt_ref(m);
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    cs_config x, y;
    cs_config_init(&x, "x");
    set_private(&x, cases[i].policy, cases[i].shape, 5);
    set_l2(&x, &l2s[cases[i].l2], 9);
    /* y: the L2's settings as a unified cache, over the misses. */
    cs_config_init(&y, "y");
    y.unified = 1;
    y.unified_cfg = x.l2;
    uint64_t *miss;
    size_t nm;
    if (!T_EQ_INT(ref_unit_misses(&x, &tr.t, 0, &miss, &nm), 0)) continue;
    T_CHECK(nm > 0 && nm <= m->n[0]);
    /* The reference agrees with itself: its L2 over one unit is one cache
    ** over the misses. */
    ref_counts l1[FMT_MORTON_MAX_DEPTH], l2[2], want;
    T_EQ_INT(ref_config_l2(&x, &tr, l1, l2), 0);
    T_EQ_INT(ref_level(&x.l2, miss, nm, &want), 0);
    T_EQ_U64(l2[0].accesses, want.accesses);
    T_EQ_U64(l2[0].hits, want.hits);
    T_EQ_U64(l2[1].compulsory, want.compulsory);
    T_EQ_U64(l2[1].fa_misses, want.fa_misses);
    /* The misses as a trace of their own, in rays of up to 5 reads. */
    mtrace *mm = mt_new(m->depth, 1);
    for (size_t j = 0; j < nm; j++) {
      mt_read(mm, 0, miss[j]);
      if (j % 5 == 4 || j + 1 == nm) mt_end_ray(mm, 0);
    }
    free(miss);
    if (mt_write(mm, "misses", "test_cachesim_l2", 1000, mpath, sizeof mpath) == 0) {
      /* y alone, and y after a per-depth config that needs every depth's
      ** stream (a config's rows must not depend on the others of its
      ** batch). */
      cs_config yz[2];
      cs_config_init(&yz[0], "z");
      set_cache(&yz[0].deflt, "fifo", 4, 2, 1, CS_INDEX_LOW, 1);
      yz[1] = y;
      for (int mode = 0; mode < 4; mode++) {
        int analytic = mode & 1, alone = mode < 2;
        cs_status st, st2;
        cs_diag d;
        cs_run *a = run_path(path, &x, 1, analytic, 2, 1, &st, &d);
        cs_run *b = run_path(mpath, alone ? &y : yz, alone ? 1 : 2, analytic, 2, 1, &st2, &d);
        if (T_EQ_INT(st, CS_OK) && T_EQ_INT(st2, CS_OK)) {
          const cs_result *a0 = find_row(a, 0, 0, CS_LEVEL_L2);
          const cs_result *aa = find_row(a, 0, CS_UNIT_ALL, CS_LEVEL_L2);
          const cs_result *b0 = find_row(b, alone ? 0 : 1, 0, CS_LEVEL_UNIFIED);
          if (T_CHECK(a0 && aa && b0)) {
            int ok = 1;
            ok &= T_EQ_U64(aa->accesses, want.accesses);
            ok &= T_EQ_U64(aa->hits, want.hits);
            ok &= T_EQ_U64(a0->accesses, b0->accesses);
            ok &= T_EQ_U64(a0->hits, b0->hits);
            ok &= T_EQ_U64(a0->misses, b0->misses);
            ok &= T_EQ_U64(aa->hits, b0->hits);
            if (T_CHECK(b0->three_c) && T_CHECK(aa->three_c)) {
              ok &= T_EQ_U64(aa->compulsory, want.compulsory);
              ok &= T_EQ_U64(aa->compulsory, b0->compulsory);
              ok &= T_EQ_INT(aa->capacity, b0->capacity);
              ok &= T_EQ_INT(aa->conflict, b0->conflict);
            }
            if (!ok)
              fprintf(stderr, "  one unit, case %zu (analytic %d): the L2 (%llu hits, reference "
                      "%llu) and the unified cache over its misses run %s (%llu hits) differ\n",
                      i, analytic, (unsigned long long)aa->hits, (unsigned long long)want.hits,
                      alone ? "alone" : "after a per-depth config",
                      (unsigned long long)b0->hits);
          }
        }
        cs_run_free(a);
        cs_run_free(b);
      }
      unlink(mpath);
    }
    mt_free(mm);
  }
  unlink(path);
  mt_free(m);
}

/* ------------------------------------------------------------------------ */
/* 4. OPT and an L2                                                         */
/* ------------------------------------------------------------------------ */

static void test_opt(void) {
  static const size_t rays[3] = {60, 30, 45};
  mtrace *m = gen_octree(5, 3, rays);
  char path[300];
  if (mt_write(m, "opt", "test_cachesim_l2", 1000, path, sizeof path)) { mt_free(m); return; }
  cs_config good, bad[4];
  cs_config_init(&good, "good");
  set_private(&good, "lru", 0, 1);
  set_l2(&good, &l2s[0], 1);
  for (int i = 0; i < 4; i++) {
    char name[16];
    snprintf(name, sizeof name, "bad%d", i);  /* no "opt" in the name */
    cs_config_init(&bad[i], name);
    set_l2(&bad[i], &l2s[1], 1);
  }
  set_private(&bad[0], "opt", 1, 1);                     /* every private depth */
  set_private(&bad[1], "lru", 1, 1);                     /* the L2 */
  set_cache(&bad[1].l2, "opt", 64, 4, 1, CS_INDEX_LOW, 1);
  set_private(&bad[2], "opt", 2, 1);                     /* a unified cache */
  set_private(&bad[3], "lru", 4, 1);                     /* one depth */
  set_cache(&bad[3].level[3], "opt", 8, 2, 1, CS_INDEX_LOW, 1);
  for (int i = 0; i < 4; i++) {
    cs_config two[2] = {good, bad[i]};
    for (int k = 0; k < 2; k++) {                        /* alone, and after a good one */
      cs_status st;
      cs_diag d;
      cs_run *run = run_path(path, k ? two : &bad[i], k ? 2 : 1, 1, 1, 1, &st, &d);
      T_EQ_INT(st, CS_E_LIMIT);
      T_CHECK(run == NULL);
      T_CHECK(d.msg[0] && !strchr(d.msg, '\n') && strstr(d.msg, "opt"));
      cs_run_free(run);
    }
  }
  /* The same configs without their L2 run. */
  for (int i = 0; i < 4; i++) {
    bad[i].has_l2 = 0;
    cs_status st;
    cs_diag d;
    cs_run *run = run_path(path, &bad[i], 1, 1, 1, 1, &st, &d);
    T_EQ_INT(st, CS_OK);
    cs_run_free(run);
  }
  unlink(path);
  mt_free(m);
}

/* ------------------------------------------------------------------------ */

int main(void) {
  const char *base = getenv("TMPDIR");
  snprintf(mt_tmpdir, sizeof mt_tmpdir, "%s/test_cachesim_l2.XXXXXX", base ? base : "/tmp");
  if (!mkdtemp(mt_tmpdir)) { perror("mkdtemp"); return 1; }
  test_hand();
  test_opt();
  test_one_unit();
  test_batches();
  rmdir(mt_tmpdir);
  return t_done();
}
