/*
** test_curves.c: the hash map and the one-pass LRU curve engines of
** cachesim (map.c, curve.c) against naive references.
**
** Every fast structure is checked access by access against the simplest
** program that computes the same thing, written independently:
**
**   1. cs_map against an unsorted array with linear search, on random
**      upsert / find / erase sequences that grow the map from its smallest
**      size, over dense, structured (Morton-like) and sparse keys; the
**      whole content is compared through cs_map_next from time to time.
**   2. cs_sd against an LRU stack kept as an array, searched linearly and
**      moved to front (the distance is the position found), on uniform,
**      Zipf-like and octree-like streams; small hints and long streams
**      force many compactions, growing footprints force growth.
**   3. cs_aa against one separate set-associative LRU cache per (sets,
**      ways), with per-way timestamps and eviction of the oldest.
**   4. cs_fa_misses(C), for every C in 0..max_dist+2, against a fully
**      associative LRU cache of C lines simulated with timestamps (with
**      and without the tail sums).
**   5. cs_curves_trace on small traces written through the formats codec
**      (several units, one of them empty, several chunks per unit, lines
**      of 1 and 8 nodes, 1, 2 and 0 threads) against the per-(unit, level)
**      naive computations, and its errors: bad arguments, the size limit,
**      a corrupt chunk.
*/
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cs_internal.h"
#include "fmt.h"
#include "t.h"

/* ------------------------------------------------------------ streams */

typedef enum stream_kind { S_UNIFORM, S_ZIPF, S_OCTREE, S_GROWING } stream_kind;

/* A stream of n line addresses over about `lines` distinct lines. */
static uint64_t *make_stream(stream_kind kind, size_t n, uint64_t lines) {
  uint64_t *s = malloc(n * sizeof *s);
  uint64_t cur = 1;
  for (size_t i = 0; i < n; i++) {
    switch (kind) {
    case S_UNIFORM:
      s[i] = t_randn(lines) * 0x10001ull;
      break;
    case S_ZIPF: { /* u^4 piles up near 0: a heavy head and a long tail */
      double u = (double)(t_rand64() >> 11) / 9007199254740992.0;
      s[i] = (uint64_t)((double)lines * u * u * u * u);
      break;
    }
    case S_OCTREE: { /* codes 8^d + a wandering offset in a small range */
      unsigned d = 2 + (unsigned)t_randn(5);
      uint64_t range = lines / 5 + 1;
      if (t_randn(4) == 0) cur = t_randn(range);
      else cur = (cur + t_randn(9)) % range;
      s[i] = (1ull << (3 * d)) + cur;
      break;
    }
    case S_GROWING: /* new lines keep coming: a quarter of the reads */
      if (t_randn(4) == 0 || i == 0) s[i] = i;
      else s[i] = s[i - 1 - t_randn(i < 64 ? i : 64)];
      break;
    }
  }
  return s;
}

/* --------------------------------------------------------- 1. cs_map */

typedef struct naive_map { uint64_t *k, *v; size_t n, cap; } naive_map;

static long nm_find(const naive_map *m, uint64_t key) {
  for (size_t i = 0; i < m->n; i++)
    if (m->k[i] == key) return (long)i;
  return -1;
}

static uint64_t rand_key(int kind, uint64_t universe) {
  switch (kind) {
  case 0: return t_randn(universe);                               /* dense */
  case 1: return (1ull << (3 * (1 + t_randn(6)))) + t_randn(universe / 6 + 1); /* Morton-like */
  default: return t_randn(universe) << 40 | 7;                    /* only high bits vary */
  }
}

static void test_map_case(int kind, uint64_t universe, size_t ops, uint64_t expect) {
  cs_map *m = cs_map_create(expect);
  naive_map nm = {malloc(universe * 8 * sizeof(uint64_t)), malloc(universe * 8 * sizeof(uint64_t)), 0, universe * 8};
  int bad = 0;
  for (size_t op = 0; op < ops && !bad; op++) {
    uint64_t key = rand_key(kind, universe);
    unsigned what = (unsigned)t_randn(10);
    long at = nm_find(&nm, key);
    if (what < 5) { /* upsert, then write through the pointer */
      int fresh = -1;
      uint64_t init = t_rand64() >> 1;
      uint64_t *v = cs_map_upsert(m, key, init, &fresh);
      if (!T_CHECK(v != NULL)) { bad = 1; break; }
      bad |= !T_EQ_INT(fresh, at < 0);
      if (at < 0) {
        bad |= !T_EQ_U64(*v, init);
        nm.k[nm.n] = key;
        nm.v[nm.n++] = init;
        at = (long)nm.n - 1;
      } else {
        bad |= !T_EQ_U64(*v, nm.v[at]);
      }
      if (t_randn(2)) *v = nm.v[at] = t_rand64() >> 1;
    } else if (what < 8) { /* find */
      uint64_t *v = cs_map_find(m, key);
      bad |= !T_EQ_INT(v != NULL, at >= 0);
      if (v && at >= 0) bad |= !T_EQ_U64(*v, nm.v[at]);
    } else { /* erase */
      bad |= !T_EQ_INT(cs_map_erase(m, key), at >= 0);
      if (at >= 0) {
        nm.k[at] = nm.k[nm.n - 1];
        nm.v[at] = nm.v[--nm.n];
      }
    }
    bad |= !T_EQ_U64(cs_map_size(m), nm.n);
    if (op % 997 == 0 || op + 1 == ops) { /* the whole content */
      uint64_t pos = 0, key2, seen = 0;
      for (uint64_t *v; (v = cs_map_next(m, &pos, &key2));) {
        long i = nm_find(&nm, key2);
        if (!T_CHECK(i >= 0) || !T_EQ_U64(*v, nm.v[i])) { bad = 1; break; }
        seen++;
      }
      bad |= !T_EQ_U64(seen, nm.n);
      for (size_t i = 0; i < nm.n; i++) {
        uint64_t *v = cs_map_find(m, nm.k[i]);
        if (!T_CHECK(v && *v == nm.v[i])) { bad = 1; break; }
      }
    }
  }
  cs_map_clear(m);
  T_EQ_U64(cs_map_size(m), 0);
  T_CHECK(cs_map_find(m, nm.n ? nm.k[0] : 0) == NULL);
  uint64_t pos = 0;
  T_CHECK(cs_map_next(m, &pos, NULL) == NULL);
  cs_map_free(m);
  free(nm.k);
  free(nm.v);
}

static void test_map(void) {
  for (int kind = 0; kind < 3; kind++) {
    test_map_case(kind, 40, 20000, 0);      /* many erasures, tiny table */
    test_map_case(kind, 3000, 30000, 0);    /* growth from the smallest size */
    test_map_case(kind, 3000, 30000, 5000); /* presized */
  }
  /* Pure growth: insert 100000 keys, then erase all in another order. */
  cs_map *m = cs_map_create(1);
  uint64_t n = 100000;
  for (uint64_t i = 0; i < n; i++) {
    uint64_t *v = cs_map_upsert(m, (1ull << 30) + i * 8, i, NULL);
    if (!T_CHECK(v)) break;
  }
  T_EQ_U64(cs_map_size(m), n);
  uint64_t bad = 0;
  for (uint64_t i = 0; i < n; i++) {
    uint64_t *v = cs_map_find(m, (1ull << 30) + i * 8);
    bad += !v || *v != i;
    bad += cs_map_find(m, (1ull << 30) + i * 8 + 1) != NULL;
  }
  T_EQ_U64(bad, 0);
  for (uint64_t i = 0; i < n; i++) bad += !cs_map_erase(m, (1ull << 30) + ((i * 7919) % n) * 8);
  T_EQ_U64(bad, 0);
  T_EQ_U64(cs_map_size(m), 0);
  cs_map_free(m);
  cs_map_free(NULL);
}

/* ---------------------------------------------------------- 2. cs_sd */

/* The LRU stack as an array, most recent first. */
typedef struct naive_stack { uint64_t *a; size_t n; } naive_stack;

static uint64_t ns_access(naive_stack *s, uint64_t line) {
  size_t p = 0;
  while (p < s->n && s->a[p] != line) p++;
  uint64_t d = p < s->n ? p : CS_SD_COLD;
  if (p == s->n) s->n++;
  memmove(s->a + 1, s->a, p * sizeof *s->a);
  s->a[0] = line;
  return d;
}

static void test_sd_case(stream_kind kind, size_t n, uint64_t lines, uint64_t hint) {
  uint64_t *str = make_stream(kind, n, lines);
  naive_stack ns = {malloc(n * sizeof(uint64_t)), 0};
  cs_sd *sd = cs_sd_create(hint);
  if (!T_CHECK(sd)) return;
  size_t bad = 0, cold = 0;
  for (size_t i = 0; i < n; i++) {
    uint64_t want = ns_access(&ns, str[i]);
    uint64_t got = cs_sd_access(sd, str[i]);
    cold += want == CS_SD_COLD;
    if (got != want && bad++ < 3)
      T_EQ_U64(got, want); /* reports the first few only */
  }
  T_EQ_U64(bad, 0);
  T_EQ_U64(cold, ns.n);
  T_CHECK(!cs_sd_failed(sd));
  cs_sd_free(sd);

  /* The batch form, in blocks of random sizes, gives the same distances. */
  ns.n = 0;
  sd = cs_sd_create(hint);
  uint64_t *dist = malloc(n * sizeof *dist);
  for (size_t i = 0; i < n;) {
    size_t m = t_randn(3) ? t_randn(40) : t_randn(20000);
    if (m > n - i) m = n - i;
    cs_sd_access_n(sd, str + i, m, dist + i);
    i += m;
  }
  bad = 0;
  for (size_t i = 0; i < n; i++) bad += dist[i] != ns_access(&ns, str[i]);
  T_EQ_U64(bad, 0);
  T_CHECK(!cs_sd_failed(sd));
  free(dist);
  cs_sd_free(sd);
  free(ns.a);
  free(str);
}

static void test_sd(void) {
  for (int k = 0; k < 3; k++) {
    stream_kind kind = (stream_kind)k;
    test_sd_case(kind, 20000, 1000, 1000);
    test_sd_case(kind, 300000, 50, 0);     /* about 300 compactions */
    test_sd_case(kind, 60000, 3000, 0);    /* growth from 1024 slots */
    test_sd_case(kind, 30000, 200, 100000); /* over-sized hint */
  }
  test_sd_case(S_GROWING, 30000, 0, 0);    /* footprint grows all along */
  test_sd_case(S_GROWING, 30000, 0, 10);
  cs_sd_free(NULL);

  /* Exact small cases: a b c a -> cold cold cold 2; a a -> 0. */
  cs_sd *sd = cs_sd_create(0);
  T_EQ_U64(cs_sd_access(sd, 10), CS_SD_COLD);
  T_EQ_U64(cs_sd_access(sd, 11), CS_SD_COLD);
  T_EQ_U64(cs_sd_access(sd, 12), CS_SD_COLD);
  T_EQ_U64(cs_sd_access(sd, 10), 2);
  T_EQ_U64(cs_sd_access(sd, 10), 0);
  T_EQ_U64(cs_sd_access(sd, 12), 1);
  T_EQ_U64(cs_sd_access(sd, 11), 2);
  cs_sd_free(sd);
}

/* ---------------------------------------------------------- 3. cs_aa */

/* One set-associative LRU cache with timestamps. */
typedef struct naive_sa {
  uint64_t sets, ways;
  uint64_t *tag, *when;          /* [sets * ways]; when 0: empty */
  uint64_t clock, misses;
} naive_sa;

static void nsa_init(naive_sa *c, uint64_t sets, uint64_t ways) {
  c->sets = sets;
  c->ways = ways;
  c->tag = calloc(sets * ways, sizeof *c->tag);
  c->when = calloc(sets * ways, sizeof *c->when);
  c->clock = c->misses = 0;
}

static void nsa_access(naive_sa *c, uint64_t line) {
  uint64_t *tag = c->tag + (line % c->sets) * c->ways;
  uint64_t *when = c->when + (line % c->sets) * c->ways;
  c->clock++;
  uint64_t victim = 0;
  for (uint64_t w = 0; w < c->ways; w++) {
    if (when[w] && tag[w] == line) {
      when[w] = c->clock;
      return;
    }
    if (when[w] < when[victim]) victim = w;
  }
  c->misses++;
  tag[victim] = line;
  when[victim] = c->clock;
}

static void nsa_free(naive_sa *c) {
  free(c->tag);
  free(c->when);
}

/* Misses of every (2^s sets, w ways), s <= S, w <= W, [s * W + w - 1]. */
static uint64_t *naive_aa(const uint64_t *str, size_t n, unsigned S, unsigned W) {
  uint64_t *m = malloc((S + 1) * W * sizeof *m);
  for (unsigned s = 0; s <= S; s++)
    for (unsigned w = 1; w <= W; w++) {
      naive_sa c;
      nsa_init(&c, 1ull << s, w);
      for (size_t i = 0; i < n; i++) nsa_access(&c, str[i]);
      m[s * W + w - 1] = c.misses;
      nsa_free(&c);
    }
  return m;
}

/* How a test feeds cs_aa its first accesses: not at all (it finds them
** by searching), through its filter (sized for a tenth of the lines, so
** that many first accesses collide and take the search), or through stack
** distances. */
typedef enum { AA_PLAIN, AA_FILTER, AA_DIST } aa_feed;

static void aa_feed_lines(cs_aa *a, aa_feed feed, cs_sd *sd, const uint64_t *str, size_t n) {
  if (feed != AA_DIST) {
    for (size_t i = 0; i < n; i++) cs_aa_access(a, str[i]);
    return;
  }
  uint64_t *dist = malloc((n ? n : 1) * sizeof *dist);
  cs_sd_access_n(sd, str, n, dist);
  cs_aa_access_n(a, str, dist, n);
  free(dist);
}

/* Each case runs with 64-bit entries (no bound on the lines) and with
** 32-bit ones (the stream's largest line as the bound), under each feed. */
static void test_aa_case(stream_kind kind, size_t n, uint64_t lines, unsigned S, unsigned W) {
  uint64_t *str = make_stream(kind, n, lines), top = 0;
  for (size_t i = 0; i < n; i++) top = str[i] > top ? str[i] : top;
  for (int run = 0; run < 2 * (AA_DIST + 1); run++) {
    int wide = run & 1, feed = run >> 1;
    cs_aa *a = cs_aa_create(S, W, wide ? UINT64_MAX : top);
    cs_sd *sd = cs_sd_create(0);
    if (!T_CHECK(a && sd)) { cs_aa_free(a); cs_sd_free(sd); break; }
    if (feed == AA_FILTER) T_CHECK(cs_aa_expect(a, lines / 10));
    uint64_t *want = naive_aa(str, n / 2, S, W);
    aa_feed_lines(a, (aa_feed)feed, sd, str, n / 2);
    const uint64_t *got = cs_aa_misses(a);
    for (unsigned k = 0; k < (S + 1) * W; k++) T_EQ_U64(got[k], want[k]);
    free(want);
    /* Continue: the counts keep accumulating, and a second read agrees. */
    want = naive_aa(str, n, S, W);
    aa_feed_lines(a, (aa_feed)feed, sd, str + n / 2, n - n / 2);
    got = cs_aa_misses(a);
    for (unsigned k = 0; k < (S + 1) * W; k++) T_EQ_U64(got[k], want[k]);
    free(want);
    cs_aa_free(a);
    cs_sd_free(sd);
  }
  free(str);
}

/* Per-set-count ways (cs_aa_create_levels): set counts with 0 ways are
** skipped and the others keep their own depth, so the cascade from fine to
** coarse crosses stacks of different depths and gaps. */
static void test_aa_levels_case(stream_kind kind, size_t n, uint64_t lines,
                                const unsigned *lw, unsigned nlev) {
  uint64_t *str = make_stream(kind, n, lines), top = 0;
  for (size_t i = 0; i < n; i++) top = str[i] > top ? str[i] : top;
  cs_aa *a = cs_aa_create_levels(nlev, lw, kind & 1 ? UINT64_MAX : top);
  if (!T_CHECK(a)) { free(str); return; }
  /* A filter for every line: most first accesses skip the search. */
  T_CHECK(cs_aa_expect(a, lines));
  T_CHECK(!cs_aa_expect(a, lines));                 /* only once */
  unsigned W = 0;
  for (unsigned s = 0; s < nlev; s++) if (lw[s] > W) W = lw[s];
  for (size_t i = 0; i < n; i++) cs_aa_access(a, str[i]);
  const uint64_t *got = cs_aa_misses(a);
  for (unsigned s = 0; s < nlev; s++)
    for (unsigned w = 1; w <= lw[s]; w++) {
      naive_sa c;
      nsa_init(&c, 1ull << s, w);
      for (size_t i = 0; i < n; i++) nsa_access(&c, str[i]);
      T_EQ_U64(got[s * W + w - 1], c.misses);
      nsa_free(&c);
    }
  cs_aa_free(a);
  free(str);
}

static void test_aa(void) {
  {
    static const unsigned lw1[] = {8, 0, 2, 0, 0, 1, 4};
    static const unsigned lw2[] = {1, 16, 0, 3, 8, 0, 0, 2};
    static const unsigned lw3[] = {0, 0, 0, 0, 5};
    static const unsigned lw4[] = {40, 0, CS_AA_LINEAR_WAYS + 1, CS_AA_LINEAR_WAYS, 3, 33};
    for (int k = 0; k < 4; k++) {
      test_aa_levels_case((stream_kind)k, 6000, 300, lw1, 7);
      test_aa_levels_case((stream_kind)k, 6000, 60, lw2, 8);
      test_aa_levels_case((stream_kind)k, 3000, 100, lw3, 5);
      test_aa_levels_case((stream_kind)k, 6000, 400, lw4, 6);
    }
    static const unsigned none[] = {0, 0};
    T_CHECK(cs_aa_create_levels(2, none, UINT64_MAX) == NULL);
  }
  for (int k = 0; k < 4; k++) {
    test_aa_case((stream_kind)k, 12000, 300, 5, 6);
    test_aa_case((stream_kind)k, 4000, 40, 3, 9);
    /* Rings (ways over CS_AA_LINEAR_WAYS) as well as plain stacks. */
    test_aa_case((stream_kind)k, 8000, 500, 3, CS_AA_LINEAR_WAYS + 24);
  }
  test_aa_case(S_UNIFORM, 3000, 5000, 7, 2);
  test_aa_case(S_ZIPF, 3000, 100, 0, 1);
  cs_aa_free(NULL);
  T_CHECK(cs_aa_create(4, 0, UINT64_MAX) == NULL);
  T_CHECK(cs_aa_create(30, 16, UINT64_MAX) == NULL);  /* beyond CS_AA_MAX_TAGS */
  cs_aa *a = cs_aa_create(21, 16, UINT64_MAX);        /* exactly at the documented limit */
  T_CHECK(a != NULL);
  if (a) cs_aa_access(a, 12345);
  if (a) T_EQ_U64(cs_aa_misses(a)[21 * 16 + 15], 1);
  cs_aa_free(a);
}

/* ------------------------------------------------ 4 and 5: traces */

static char tmpdir[256];

typedef struct ray { uint64_t *c; size_t n; } ray;
typedef struct unit_rays { ray *r; size_t n; } unit_rays;

/* One ray of a depth-first walk under depth D: descend, climb and take
** another child, sometimes restart at the root. */
static ray make_ray(unsigned D, uint64_t region) {
  ray r;
  r.n = t_randn(5) == 0 ? 0 : 1 + t_randn(5 * D);
  r.c = malloc((r.n ? r.n : 1) * sizeof *r.c);
  uint64_t cur = 1;
  for (size_t i = 0; i < r.n; i++) {
    unsigned d = fmt_morton_depth(cur);
    unsigned m = (unsigned)t_randn(100);
    if (i == 0 || m < 3) cur = 1;
    else if (m < 60 && d + 1 < D) /* descend, favouring the region's octants */
      cur = fmt_morton_child(cur, (unsigned)((region >> (3 * d)) + t_randn(3)) & 7u);
    else if (d > 0) {
      unsigned k = 1 + (unsigned)t_randn(d);
      cur = fmt_morton_child(cur >> (3 * k), (unsigned)t_randn(8));
    } else cur = 1;
    r.c[i] = cur;
  }
  return r;
}

/* Write K units of rays (unit `empty` gets none) to tmpdir/name. */
static int write_trace(const char *path, unit_rays *u, uint32_t K, unsigned D, size_t rays,
                       uint32_t empty, uint32_t chunk) {
  fmt_trace_header h;
  fmt_trace_header_init(&h);
  h.depth = D;
  h.units = K;
  snprintf(h.scene, sizeof h.scene, "test_curves");
  fmt_write_opts o;
  fmt_write_opts_default(&o);
  o.chunk_accesses = chunk;
  fmt_trace_writer *w = NULL;
  fmt_error err;
  if (fmt_tw_create(path, &h, &o, &w, &err)) return 0;
  for (uint32_t k = 0; k < K; k++) {
    u[k].n = k == empty ? 0 : rays;
    u[k].r = calloc(rays, sizeof *u[k].r);
    uint64_t region = t_rand64();
    for (size_t i = 0; i < u[k].n; i++) {
      if (i % 50 == 0) region = t_rand64();
      u[k].r[i] = make_ray(D, region);
    }
  }
  /* Interleave the units' rays, as a renderer would. */
  for (size_t i = 0; i < rays; i++)
    for (uint32_t k = 0; k < K; k++)
      if (i < u[k].n && fmt_tw_ray(w, k, u[k].r[i].c, u[k].r[i].n, 0)) {
        fmt_tw_free(w);
        return 0;
      }
  int ok = fmt_tw_close(w, &err) == FMT_OK;
  fmt_tw_free(w);
  return ok;
}

static void free_rays(unit_rays *u, uint32_t K) {
  for (uint32_t k = 0; k < K; k++) {
    for (size_t i = 0; i < u[k].n; i++) free(u[k].r[i].c);
    free(u[k].r);
  }
}

/* The line stream of (unit, level). */
static uint64_t *level_stream(const unit_rays *u, unsigned level, uint32_t line_nodes, size_t *n) {
  size_t k = 0, cap = 64;
  uint64_t *s = malloc(cap * sizeof *s);
  for (size_t i = 0; i < u->n; i++)
    for (size_t j = 0; j < u->r[i].n; j++) {
      uint64_t c = u->r[i].c[j];
      if (fmt_morton_depth(c) != level) continue;
      if (k == cap) {
        uint64_t *g = realloc(s, (cap *= 2) * sizeof *s);
        if (!g) { perror("test_curves"); exit(1); }
        s = g;
      }
      s[k++] = cs_line_of(c, line_nodes);
    }
  *n = k;
  return s;
}

/* A fully associative LRU cache of C lines, with timestamps: its misses. */
static uint64_t naive_fa_misses(const uint64_t *s, size_t n, uint64_t C) {
  if (C == 0) return n;
  naive_sa c;
  nsa_init(&c, 1, C);
  for (size_t i = 0; i < n; i++) nsa_access(&c, s[i]);
  nsa_free(&c);
  return c.misses;
}

/* Check one curve set against the naive computation on the rays; returns
** the longest (unit, level) stream. */
static size_t check_curves(const cs_curves *cv, const unit_rays *u, uint32_t K, unsigned D,
                         uint32_t line_nodes, unsigned S, unsigned W, int full_fa) {
  size_t e = 0, longest = 0;
  for (uint32_t k = 0; k < K; k++) {
    for (unsigned d = 0; d < D; d++) {
      size_t n;
      uint64_t *s = level_stream(&u[k], d, line_nodes, &n);
      if (n == 0) {
        free(s);
        continue;
      }
      if (n > longest) longest = n;
      const cs_fa_curve *f = cs_curves_fa(cv, e);
      if (!T_CHECK(f != NULL)) {
        free(s);
        return longest;
      }
      T_EQ_INT(f->unit, k);
      T_EQ_INT(f->level, d);
      T_EQ_U64(f->line_nodes, line_nodes);
      T_EQ_U64(f->accesses, n);

      /* The naive stack distances. */
      naive_stack ns = {malloc(n * sizeof(uint64_t)), 0};
      uint64_t *hist = calloc(n + 1, sizeof *hist), top = 0, cold = 0;
      for (size_t i = 0; i < n; i++) {
        uint64_t dd = ns_access(&ns, s[i]);
        if (dd == CS_SD_COLD) cold++;
        else {
          hist[dd]++;
          if (dd + 1 > top) top = dd + 1;
        }
      }
      T_EQ_U64(f->cold, cold);
      T_EQ_U64(f->max_dist, top ? top - 1 : 0);
      uint64_t diff = 0;
      for (uint64_t i = 0; i <= f->max_dist; i++) diff += f->dist[i] != hist[i];
      T_EQ_U64(diff, 0);
      T_CHECK(f->tail != NULL);

      /* 4. misses(C) against a simulated FA LRU cache, with and without
      ** the tail sums (every C on full runs, a sample otherwise). */
      cs_fa_curve notail = *f;
      notail.tail = NULL;
      for (uint64_t C = 0; C <= f->max_dist + 2; C++) {
        if (!full_fa && C > 3 && C + 3 < f->max_dist && t_randn(8)) continue;
        uint64_t want = naive_fa_misses(s, n, C);
        T_EQ_U64(cs_fa_misses(f, C), want);
        T_EQ_U64(cs_fa_misses(&notail, C), want);
      }
      T_EQ_U64(cs_fa_misses(f, UINT64_MAX), cold);

      /* The all-associativity curve. */
      const cs_aa_curve *a = cs_curves_aa(cv, e);
      if (W == 0) {
        T_CHECK(a == NULL);
      } else if (T_CHECK(a != NULL)) {
        T_EQ_INT(a->unit, k);
        T_EQ_INT(a->level, d);
        T_EQ_U64(a->accesses, n);
        T_EQ_U64(a->max_log2_sets, S);
        T_EQ_U64(a->max_ways, W);
        uint64_t *want = naive_aa(s, n, S, W);
        diff = 0;
        for (unsigned i = 0; i < (S + 1) * W; i++) diff += a->misses[i] != want[i];
        T_EQ_U64(diff, 0);
        free(want);
      }
      free(hist);
      free(ns.a);
      free(s);
      e++;
    }
  }
  T_EQ_U64(cs_curves_count(cv), e);
  T_CHECK(cs_curves_fa(cv, e) == NULL);
  T_CHECK(cs_curves_aa(cv, e) == NULL);
  return longest;
}

/* A shallow trace with long level streams: cs_curves_trace replays each
** level in blocks of a few thousand lines (CS_CURVE_BLOCK), so streams of
** several blocks check that the blocks join up. */
static void test_trace_long_levels(void) {
  const uint32_t K = 2;
  const unsigned D = 4;
  unit_rays u[2];
  char path[300];
  snprintf(path, sizeof path, "%s/long.trace", tmpdir);
  if (!T_CHECK(write_trace(path, u, K, D, 5000, K, 1u << 22))) return;
  fmt_trace_reader *r = NULL;
  fmt_error err;
  if (T_CHECK(fmt_tr_open(path, &r, &err) == FMT_OK)) {
    for (uint32_t ln = 1; ln <= 8; ln += 7) {
      cs_curves *cv = NULL;
      cs_diag diag;
      if (!T_EQ_INT(cs_curves_trace(r, ln, 3, 4, 2, &cv, &diag), CS_OK)) continue;
      size_t longest = check_curves(cv, u, K, D, ln, 3, 4, 0);
      T_CHECK(longest > 3 * 4096);
      cs_curves_free(cv);
    }
  }
  fmt_tr_free(r);
  unlink(path);
  free_rays(u, K);
}

static void test_trace_curves(void) {
  const uint32_t K = 4;
  const unsigned D = 7;
  unit_rays u[4];
  char path[300];
  snprintf(path, sizeof path, "%s/curves.trace", tmpdir);
  if (!T_CHECK(write_trace(path, u, K, D, 700, 2, 1000))) return;

  fmt_trace_reader *r = NULL;
  fmt_error err;
  if (!T_CHECK(fmt_tr_open(path, &r, &err) == FMT_OK)) return;
  T_CHECK(fmt_tr_chunk_count(r) > 2 * K); /* several chunks per unit */

  static const struct { uint32_t line_nodes; unsigned S, W, threads; int full_fa; } runs[] = {
    {1, 4, 4, 1, 1}, {8, 3, 5, 2, 1}, {1, 0, 0, 0, 0}, {8, 6, 2, 3, 0}, {1, 2, 8, 5, 0}};
  for (size_t i = 0; i < sizeof runs / sizeof runs[0]; i++) {
    cs_curves *cv = NULL;
    cs_diag diag;
    cs_status st = cs_curves_trace(r, runs[i].line_nodes, runs[i].S, runs[i].W, runs[i].threads,
                                   &cv, &diag);
    if (!T_EQ_INT(st, CS_OK)) {
      fprintf(stderr, "cs_curves_trace: %s\n", diag.msg);
      continue;
    }
    check_curves(cv, u, K, D, runs[i].line_nodes, runs[i].S, runs[i].W, runs[i].full_fa);
    cs_curves_free(cv);
  }
  cs_curves_free(NULL);
  T_EQ_U64(cs_curves_count(NULL), 0);

  /* Bad arguments and the size limit. */
  cs_curves *cv = (cs_curves *)(void *)&err; /* must be reset to NULL */
  cs_diag diag;
  memset(&diag, 0, sizeof diag);
  T_EQ_INT(cs_curves_trace(r, 3, 0, 0, 1, &cv, &diag), CS_E_ARG);
  T_CHECK(cv == NULL);
  T_EQ_INT(diag.status, CS_E_ARG);
  T_CHECK(strstr(diag.msg, "line_nodes") != NULL);
  T_EQ_INT(cs_curves_trace(r, 1, 24, 16, 1, &cv, &diag), CS_E_LIMIT);
  T_EQ_INT(cs_curves_trace(NULL, 1, 0, 0, 1, &cv, &diag), CS_E_ARG);
  fmt_tr_free(r);

  /* A corrupt chunk of unit 1: CS_E_TRACE with the codec's message. */
  r = NULL;
  if (T_CHECK(fmt_tr_open(path, &r, &err) == FMT_OK)) {
    size_t first, count;
    fmt_tr_unit_chunks(r, 1, &first, &count);
    const fmt_chunk_info *ci = fmt_tr_chunk(r, first + count - 1);
    uint64_t off = ci->offset + ci->size / 2;
    fmt_tr_free(r);
    r = NULL;
    FILE *fp = fopen(path, "r+b");
    if (T_CHECK(fp)) {
      fseek(fp, (long)off, SEEK_SET);
      int ch = fgetc(fp);
      fseek(fp, (long)off, SEEK_SET);
      fputc(ch ^ 0x40, fp);
      fclose(fp);
    }
    if (T_CHECK(fmt_tr_open(path, &r, &err) == FMT_OK)) {
      for (unsigned threads = 1; threads <= 2; threads++) {
        memset(&diag, 0, sizeof diag);
        T_EQ_INT(cs_curves_trace(r, 1, 2, 2, threads, &cv, &diag), CS_E_TRACE);
        T_CHECK(cv == NULL);
        T_EQ_INT(diag.status, CS_E_TRACE);
        T_CHECK(strstr(diag.msg, "unit 1") != NULL);
        T_CHECK(strstr(diag.msg, "checksum") != NULL);
      }
    }
    fmt_tr_free(r);
  }
  unlink(path);
  free_rays(u, K);
}

int main(void) {
  const char *base = getenv("TMPDIR");
  snprintf(tmpdir, sizeof tmpdir, "%s/test_curves.XXXXXX", base ? base : "/tmp");
  if (!mkdtemp(tmpdir)) {
    perror("mkdtemp");
    return 1;
  }
  test_map();
  test_sd();
  test_aa();
  test_trace_curves();
  test_trace_long_levels();
  rmdir(tmpdir);
  return t_done();
}
