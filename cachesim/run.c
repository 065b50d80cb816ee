/*
** run.c: the batch runner, cs_run_trace().
**
** A run simulates many configs over one decode pass of a trace.  Its work
** is organised around streams and consumers:
**
**   - A stream is the sequence of line addresses that one cache of one unit
**     sees: the reads of one depth (or of every depth, for a unified cache)
**     mapped to lines of 1 or 8 nodes, with runs of one line cut to their
**     first two reads.  The second read of a run is a hit that may still
**     change the policy's state (LIP moves a line inserted at the LRU end to
**     the MRU end, RRIP sets a new line's RRPV to 0), but after it the line
**     is where every policy here puts a line just hit, so a third read
**     changes nothing; OPT's decisions depend only on the order of next
**     uses, which cutting keeps.  So the cut stream gives the same misses
**     with fewer steps (the tests check it against a reference that replays
**     every read).  The cut pays only where a step is dear (stack
**     distances, the distinct count, OPT's next uses): when no stream of a
**     run needs those, no stream is cut (split_uncut); caches take a
**     repeat in a few nanoseconds, and the all-associativity pass skips
**     a repeat of the line before by itself.  Streams are shared: every
**     config whose level d has 8-node lines reads the same stream.
**   - A consumer is one (config, level) whose outcome needs the stream: a
**     simulated cache, or a level read off the stream's stack-distance
**     histogram.  Levels whose outcome is known are decided before the pass
**     and have no consumer (plan(), the "simulate only what the scene calls
**     for" rule; --explain prints the decisions):
**       empty     the trace never reads the depth;
**       bypass    misses = accesses;
**       infinite  misses = distinct lines;
**       fits      the cache holds every line the level can hold in its set
**                 (fully associative: lines >= footprint; any index: ways
**                 >= footprint; low index with 2^k sets: lines >= every
**                 possible line of the depth) under a policy that fills
**                 empty ways first: misses = distinct lines;
**       curve     LRU, fully associative, and the stream's stack distances
**                 are computed anyway (for the 3C split): misses read off
**                 the histogram.
**     A level of one way counts as LRU under any policy (lru_equivalent:
**     one victim, and every policy puts a missing line in), and so does
**     one of two ways under tree or bit pseudo-LRU, for `curve` and for
**     the all-associativity pass below.
**
**     Two or more set-associative LRU levels on one stream share one
**     all-associativity pass instead (group_aa; reported as `simulated`).
**     And a level whose cache an earlier config already has on the same
**     stream shares that consumer (twins, at plan_level): a sweep that
**     varies one depth simulates each other depth's cache once.
**     With --sample, a stream of a level whose footprint is large keeps
**     only the lines whose hash is under the rate, and its caches are
**     scaled to it (SHARDS), with 4 disjoint replicates for the error.
**
** The pass, for each unit in turn (caches are private, so units are
** independent; each consumer's cache is reset between units):
**   1. if a consumer needs next-use times (OPT), walk the unit's chunks
**      backwards once and build each such stream's next-use table;
**   2. decode each chunk of the unit a window of whole rays (about a
**      block of reads: CS_BLOCK, or CS_BLOCK_BIG when the replayed caches
**      are big, pick_block) at a time and split its codes into the streams
**      (cutting runs, sampling), counting reads per depth;
**   3. run the block's jobs on the thread pool: each stream's stack
**      distances (if needed) and all-associativity pass, and each
**      consumer's cache over its stream;
**   4. at the unit's end, check the per-depth counts and footprints
**      against the footer, and turn the counters into the unit's rows (3C
**      from the histogram).
** When no level needs a stream (every level of every config decided from
** the footer, as for `naive`), steps 1-3 are skipped: the trace's chunks
** are not even read.  Then the rows of every unit are summed into the
** CS_UNIT_ALL rows, and each config with a shared L2 gets its L2 replay
** (l2_pass: the private caches again, read by read, round-robin by ray).
**
** Memory is the caches, one block's streams (8 bytes per read), the stack
** distance state (about 30 bytes per distinct line), the all-associativity
** stacks (2^(k+1) * ways * 8 bytes, mapped as touched) with their filter
** of first accesses (CS_AA_FILTER_BITS per distinct line) and, for OPT only,
** 8 bytes per collapsed read of the unit's OPT streams.
*/
#include "cs_internal.h"

#include <assert.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* A sampled stream is split by hash into this many disjoint replicates,
** each simulated with the cache scaled to its own rate; the spread of their
** estimates gives the sampled rows' error.  Default 4: fewer gives a noisy
** error estimate, more costs nothing in accesses (the replicates together
** are one more sample's worth) but more small caches. */
#define CS_SAMPLE_GROUPS 4
/* Set-associative LRU levels on one stream are answered together by one
** all-associativity pass (curve.c, cs_aa) when at least CS_AA_MIN_GROUP of
** them have low index, 2^k sets with k <= CS_AA_MAX_LOG2 and at most
** CS_AA_MAX_WAYS ways.  Defaults 2, 20 and 128: one pass costs about what
** two to four replays of an 8-way cache do, and its stacks take
** 2^(k+1) * ways * 8 bytes (mapped lazily: only the sets a stream touches
** cost memory); larger
** geometries are replayed one by one. */
#define CS_AA_MIN_GROUP 2
#define CS_AA_MAX_LOG2 20
#define CS_AA_MAX_WAYS 128
/* Most threads a run uses, whatever opts.threads says. */
#define CS_MAX_THREADS 64u

/* A stream of one unit (see the essay). */
typedef struct stream {
  int level;                     /* depth, or -1: every depth (unified) */
  uint32_t line_nodes;           /* 1 or 8 */
  int need_sd;                   /* compute stack distances (3C, curves) */
  int need_distinct;             /* count distinct lines (no sd, 8-node lines) */
  int need_next;                 /* build next-use tables (OPT) */
  uint64_t *buf;                 /* this block's lines (runs cut, unless
                                    R->uncut) */
  uint64_t *dist;                /* their stack distances, when need_sd */
  size_t n, cap;                 /* used and allocated entries of buf */
  uint64_t kept;                 /* reads this unit, after cutting (all of
                                    them when R->uncut) */
  uint64_t base;                 /* collapsed index of buf[0] */
  cs_sd *sd;                     /* stack distances, when need_sd */
  uint64_t *hist;                /* hist[k]: reuses at distance k; at the
                                    unit's end, reuses at distance >= k
                                    (hist_to_tails) */
  uint64_t hist_len;             /* entries of hist in use */
  uint64_t hist_cap;             /* entries allocated */
  uint64_t cold;                 /* first references (sd or seen) */
  cs_map *seen;                  /* distinct lines, when need_distinct */
  uint64_t *next;                /* next-use table of the unit, need_next */
  uint64_t next_len;             /* entries of next */
  int sampled;                   /* keeps only lines whose hash is under
                                    threshold (SHARDS); see sample_accepts */
  int group;                     /* -1, or the replicate 0..3 this stream is */
  long rep[CS_SAMPLE_GROUPS];    /* replicate streams of a sampled stream */
  cs_aa *aa;                     /* all-associativity LRU, when aa_ways > 0 */
  unsigned aa_log2, aa_ways;     /* its bounds: sets 2^0..2^aa_log2, ways */
  unsigned aa_lw[CS_AA_MAX_LOG2 + 1]; /* ways needed at each set count 2^k
                                    (0: none of its levels has 2^k sets) */
  unsigned aa_users;             /* candidate consumers (group_aa) */
} stream;

/* One (config, level) that needs the pass. */
typedef struct consumer {
  size_t config;                 /* index into the configs */
  int level;                     /* depth, or -1 for the unified cache */
  int how;                       /* CS_HOW_SIMULATED or CS_HOW_CURVE */
  size_t stream;                 /* index into the run's streams */
  cs_level_cfg cfg;              /* the level's settings (scaled if sampled) */
  double rate;                   /* sampling rate of its stream, 1 if exact */
  cs_cache *cache;               /* when simulated */
  int aa_candidate;              /* LRU (or lru_equivalent) that the
                                    stream's all-associativity pass could
                                    answer (group_aa) */
  int aa;                        /* answered by it */
  size_t explain;                /* its line in the run's explain list */
} consumer;

/* A decided level before the pass: what each unit's row will be made of. */
typedef struct decision {
  int how;                       /* cs_how */
  const cs_level_cfg *cfg;       /* settings (NULL for empty) */
  long consumer;                 /* index into consumers, or -1 */
  long stream;                   /* stream giving distinct lines / 3C, or -1 */
  long rep[CS_SAMPLE_GROUPS];    /* replicate consumers when sampled */
} decision;

struct cs_run {
  cs_result *rows;               /* the output rows */
  size_t nrows, caprows;
  cs_explain *explain;           /* one per decided (config, level) */
  size_t nexplain, capexplain;
};

typedef struct job {             /* one unit of work of a chunk */
  int kind;                      /* 0: stack distances of a stream, 1: a
                                    cache, 2: all-associativity of a stream */
  size_t index;                  /* stream or consumer */
} job;

typedef struct runner {
  fmt_trace_reader *r;
  const fmt_trace_header *h;
  const cs_config *configs;
  size_t nconfigs;
  const cs_run_opts *opts;
  unsigned depth;                /* trace depth: levels 0..depth-1 */
  unsigned levels;               /* rows per (config, unit): depth + 1 total */
  stream *streams;
  size_t nstreams;
  long level_stream[CS_MAX_LEVELS + 1][2][2]; /* stream of (depth, ln 1/8,
                                    sampled), or -1; depth CS_MAX_LEVELS is
                                    the unified (every depth) stream */
  long route[CS_MAX_LEVELS][8];  /* streams that read a code of each depth,
                                    ended by -1 (at most 4 + 4 unified) */
  uint64_t *last;                /* [nstreams] last line routed (collapse) */
  uint8_t *again;                /* [nstreams] the last line was a repeat */
  uint64_t threshold;            /* SHARDS: keep a line if hash >> 40 < this */
  int simple;                    /* split_simple applies (see there) */
  int uncut;                     /* ... and split_uncut: no stream needs its
                                    runs cut (see there) */
  uint32_t block;                /* reads a block: CS_BLOCK, or CS_BLOCK_BIG
                                    when the caches are big (pick_block) */
  uint64_t *sink;                /* [block] where split_simple drops the
                                    reads of depths no stream wants */
  consumer *cons;
  size_t ncons;
  void *arena;                   /* the replayed caches' arrays, all in one
                                    block (huge pages: a batch of many small
                                    caches first-touches tens of megabytes) */
  size_t arena_bytes;
  cs_map *twins;                 /* cache_key -> the consumer planned first
                                    for that cache on that stream (plan_level
                                    step 6), when analytic decisions are on */
  decision *dec;                 /* [config * depth + level]; unified: level 0 */
  job *jobs;                     /* [nstreams + ncons] */
  size_t njobs;
  size_t next_job;               /* work queue index (atomic) */
  int failed;                    /* a job ran out of memory */
  pthread_barrier_t start, end;  /* the pool meets here around each block */
  pthread_mutex_t ready_lock;    /* with ready_cond: holds the pool back */
  pthread_cond_t ready_cond;     /*   until the barriers are made */
  int ready;                     /* the barriers exist */
  int sync;                      /* ready_lock and ready_cond exist */
  int quit;                      /* pool threads leave at the next start */
  unsigned pool_size;            /* helper threads running */
  pthread_t tid[64];             /* their ids */
  cs_result *unit_rows;          /* [config][levels] rows of the current unit */
  cs_run *run;
} runner;

/* ---------------------------------------------------------------------- */
/* Small helpers                                                          */
/* ---------------------------------------------------------------------- */

static int is_pow2(uint64_t x) { return x && !(x & (x - 1)); }

/* How many distinct lines depth d can have at all. */
static uint64_t possible_lines(unsigned d, uint32_t line_nodes) {
  if (d == 0) return 1;
  unsigned bits = 3 * d - (line_nodes == 8 ? 3 : 0);
  return bits >= 63 ? UINT64_MAX : 1ull << bits;
}

static cs_status push_row(cs_run *run, const cs_result *row) {
  if (run->nrows == run->caprows) {
    size_t cap = run->caprows ? 2 * run->caprows : 64;
    cs_result *p = realloc(run->rows, cap * sizeof *p);
    if (!p) return CS_E_NOMEM;
    run->rows = p;
    run->caprows = cap;
  }
  run->rows[run->nrows++] = *row;
  return CS_OK;
}

static cs_status push_explain(cs_run *run, size_t config, int level, int how,
                              const char *fmt, ...) __attribute__((format(printf, 5, 6)));
static cs_status push_explain(cs_run *run, size_t config, int level, int how,
                              const char *fmt, ...) {
  if (run->nexplain == run->capexplain) {
    size_t cap = run->capexplain ? 2 * run->capexplain : 64;
    cs_explain *p = realloc(run->explain, cap * sizeof *p);
    if (!p) return CS_E_NOMEM;
    run->explain = p;
    run->capexplain = cap;
  }
  cs_explain *e = &run->explain[run->nexplain++];
  e->config = config;
  e->level = level;
  e->how = how;
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(e->why, sizeof e->why, fmt, ap);
  va_end(ap);
  return CS_OK;
}

static long new_stream(runner *R, int level, uint32_t line_nodes, int sampled, int group) {
  stream *p = realloc(R->streams, (R->nstreams + 1) * sizeof *p);
  if (!p) return -1;
  R->streams = p;
  stream *s = &R->streams[R->nstreams];
  memset(s, 0, sizeof *s);
  s->level = level;
  s->line_nodes = line_nodes;
  s->sampled = sampled;
  s->group = group;
  for (int g = 0; g < CS_SAMPLE_GROUPS; g++) s->rep[g] = -1;
  return (long)R->nstreams++;
}

/* The stream of (level, line_nodes, sampled), created on first use; a
** sampled stream comes with its CS_SAMPLE_GROUPS replicates. */
static long get_stream(runner *R, int level, uint32_t line_nodes, int sampled) {
  long *slot = &R->level_stream[level < 0 ? CS_MAX_LEVELS : level][line_nodes == 8][sampled];
  if (*slot >= 0) return *slot;
  long si = new_stream(R, level, line_nodes, sampled, -1);
  if (si < 0) return -1;
  for (int g = 0; sampled && g < CS_SAMPLE_GROUPS; g++) {
    long r = new_stream(R, level, line_nodes, 1, g);
    if (r < 0) return -1;
    R->streams[si].rep[g] = r;
  }
  *slot = si;
  return si;
}

/* Whether (level, line_nodes) is sampled: --sample below 1 and a footprint
** of at least opts.sample_exact_below nodes in some unit. */
static int want_sample(const runner *R, int level) {
  if (R->opts->sample >= 1.0) return 0;
  for (uint32_t u = 0; u < R->h->units; u++) {
    const fmt_unit_stats *us = fmt_tr_unit_stats(R->r, u);
    uint64_t f = 0;
    if (level >= 0) f = us->level_footprint[level];
    else for (unsigned d = 0; d < R->depth; d++) f += us->level_footprint[d];
    if (f >= R->opts->sample_exact_below) return 1;
  }
  return 0;
}

/* ---------------------------------------------------------------------- */
/* Planning: decide each (config, level) before the pass                  */
/* ---------------------------------------------------------------------- */

/* Largest per-unit footprint of depth d (nodes). */
static uint64_t max_footprint(const runner *R, unsigned d) {
  uint64_t m = 0;
  for (uint32_t u = 0; u < R->h->units; u++) {
    uint64_t f = fmt_tr_unit_stats(R->r, u)->level_footprint[d];
    if (f > m) m = f;
  }
  return m;
}

/* The cache of l scaled to a sample of `rate` (SHARDS): the sets shrink by
** the rate (to a power of two under the low index) and the ways stay; when
** fewer than one set would be left, a single set keeps lines * rate ways. */
static cs_level_cfg scale_level(const cs_level_cfg *l, double rate) {
  cs_level_cfg c = *l;
  if (rate >= 1.0) return c;
  uint64_t sets = cs_level_sets(l), ways = l->lines / sets;
  double want = (double)sets * rate;
  if (want >= 1.0) {
    uint64_t s2 = (uint64_t)(want + 0.5);
    if (l->index == CS_INDEX_LOW) {          /* nearest power of two */
      uint64_t p = 1;
      while (p * 2 <= s2) p *= 2;
      s2 = (s2 - p > 2 * p - s2) ? 2 * p : p;
    }
    c.lines = s2 * ways;
    c.ways = l->ways == 0 ? 0 : ways;
  } else {
    uint64_t w = (uint64_t)((double)l->lines * rate + 0.5);
    c.lines = w ? w : 1;
    c.ways = 0;                                /* one set */
  }
  return c;
}

static cs_status add_consumer(runner *R, size_t ci, int level, int how, long si,
                              const cs_level_cfg *l, double rate) {
  consumer *p = realloc(R->cons, (R->ncons + 1) * sizeof *p);
  if (!p) return CS_E_NOMEM;
  R->cons = p;
  consumer *c = &R->cons[R->ncons++];
  memset(c, 0, sizeof *c);
  c->config = ci;
  c->level = level;
  c->how = how;
  c->stream = (size_t)si;
  c->cfg = scale_level(l, rate);
  c->rate = rate;
  if (how == CS_HOW_SIMULATED) {
    /* Checked now, made by make_caches() once group_aa() has taken the
    ** levels the all-associativity pass answers: they never get one. */
    cs_status st = cs_cache_check(&c->cfg);
    if (st) return st;
    if (l->policy && (l->policy->flags & CS_POL_NEXT_USE)) R->streams[si].need_next = 1;
  }
  return CS_OK;
}

/* Whether a cache of `ways` ways under policy ops misses exactly where an
** LRU cache of the same geometry does, so that LRU's one-pass shortcuts
** (the stack-distance curve, the all-associativity pass) may answer it:
** LRU itself; any policy at one way, because a set of one way has one
** victim and the engine always puts a missing line in its set (no policy
** here bypasses), so after every access the way holds the line just read
** whatever the policy's state says; and at two ways the policies whose
** ops say so (CS_POL_LRU_AT_2: tree and bit pseudo-LRU). */
static int lru_equivalent(const cs_policy_ops *ops, uint64_t ways) {
  return (ops->flags & CS_POL_LRU_STACK) || ways == 1 ||
         (ways == 2 && (ops->flags & CS_POL_LRU_AT_2));
}

/* What --explain adds after the policy's name when lru_equivalent() let a
** policy other than LRU take LRU's shortcuts. */
static const char *lru_note(const cs_policy_ops *ops, uint64_t ways) {
  if (ops->flags & CS_POL_LRU_STACK) return "";
  return ways == 1 ? " (one way: the same misses as LRU)" : " (two ways: the same misses as LRU)";
}

/* Twins.  Two (config, level) pairs that put the same cache on the same
** stream have the same outcome: the later one shares the consumer of the
** earlier one (a sweep that varies one depth repeats the caches of every
** other depth in each of its configs).  The same cache is the same kind,
** lines, sets, policy, line size, index and seed; the size account's bits
** change only bytes, which each row works out from its own config.  The
** key hashes those with the stream; a key found with another cache behind
** it (a hash collision) just gets no twin. */
static int same_cache(const cs_level_cfg *a, const cs_level_cfg *b) {
  return a->kind == b->kind && a->lines == b->lines && cs_level_sets(a) == cs_level_sets(b) &&
         cs_level_policy(a) == cs_level_policy(b) && a->line_nodes == b->line_nodes &&
         a->index == b->index && a->seed == b->seed;
}
static uint64_t cache_key(long stream_index, const cs_level_cfg *l) {
  const cs_policy_ops *ops = cs_level_policy(l);
  const uint64_t field[] = {(uint64_t)stream_index, (uint64_t)l->kind, l->lines,
                            cs_level_sets(l), (uint64_t)(uintptr_t)ops, /* one run's map */
                            (uint64_t)l->line_nodes << 8 | (uint64_t)l->index, l->seed};
  uint64_t h = 0;
  for (size_t i = 0; i < sizeof field / sizeof field[0]; i++) h = cs_mix64(h ^ field[i]);
  return h == CS_NO_LINE ? h - 1 : h;
}

/* Decide level `level` (or the unified cache, level -1) of config ci.
**   1. no reads: empty.  2. bypass.  3. infinite.
**   4. fits (see the essay), when analytic decisions are on.
**   5. curve, when the stream's stack distances are computed anyway.
**   6. otherwise simulate, unless (analytic decisions on, no sampling)
**      an earlier config has the same cache on the same stream: then share
**      its consumer (twins, above). */
static cs_status plan_level(runner *R, size_t ci, int level, cs_diag *diag) {
  const cs_config *cf = &R->configs[ci];
  const cs_level_cfg *l = level < 0 ? &cf->unified_cfg : cs_config_level(cf, (unsigned)level);
  decision *d = &R->dec[ci * R->depth + (level < 0 ? 0 : (unsigned)level)];
  const fmt_unit_stats *tot = fmt_tr_total_stats(R->r);
  uint64_t acc = level < 0 ? tot->accesses : tot->level_accesses[level];
  const char *cname = cf->name;
  char lv[16];
  snprintf(lv, sizeof lv, level < 0 ? "unified" : "depth %d", level);
  d->cfg = l;
  d->consumer = d->stream = -1;
  cs_run *run = R->run;
  if (acc == 0) {                                                     /* 1 */
    d->how = CS_HOW_EMPTY;
    return push_explain(run, ci, level, d->how, "%s: the trace reads no node here", lv);
  }
  if (l->kind == CS_KIND_BYPASS) {                                    /* 2 */
    d->how = CS_HOW_BYPASS;
    return push_explain(run, ci, level, d->how, "%s: bypass, misses = %" PRIu64 " reads",
                        lv, acc);
  }
  uint32_t ln = l->line_nodes == 8 ? 8 : 1;
  /* Distinct lines come from the footer for 1-node lines of one depth;
  ** otherwise from the stream. */
  int footer_distinct = ln == 1 && level >= 0;
  if (l->kind == CS_KIND_INFINITE) {                                  /* 3 */
    d->how = CS_HOW_INFINITE;
    if (!footer_distinct) {
      if ((d->stream = get_stream(R, level, ln, 0)) < 0) return CS_E_NOMEM;
      stream *s = &R->streams[d->stream];
      if (R->opts->three_c) s->need_sd = 1; else s->need_distinct = 1;
    }
    return push_explain(run, ci, level, d->how, "%s: infinite, misses = distinct lines", lv);
  }
  (void)cname;
  uint64_t sets = cs_level_sets(l);
  const cs_policy_ops *ops = cs_level_policy(l);
  if (R->opts->analytic && (ops->flags & CS_POL_FILLS_FIRST)) {       /* 4 */
    int fits = 0;
    char why[96] = "";
    if (level >= 0 && max_footprint(R, (unsigned)level) <= l->lines / sets) {
      fits = 1;                  /* any index: one set could hold them all */
      snprintf(why, sizeof why, "%" PRIu64 " %s >= footprint %" PRIu64 " nodes",
               l->lines / sets, sets == 1 ? "lines" : "ways", max_footprint(R, (unsigned)level));
    } else if (level >= 0 && l->index == CS_INDEX_LOW && is_pow2(sets) &&
               possible_lines((unsigned)level, ln) <= l->lines) {
      fits = 1;
      snprintf(why, sizeof why, "%" PRIu64 " lines in 2^k sets hold all %" PRIu64
               " possible lines", l->lines, possible_lines((unsigned)level, ln));
    }
    if (fits) {
      d->how = CS_HOW_FITS;
      if (!footer_distinct || R->opts->three_c) {
        if (!footer_distinct) {
          if ((d->stream = get_stream(R, level, ln, 0)) < 0) return CS_E_NOMEM;
          stream *s = &R->streams[d->stream];
          if (R->opts->three_c) s->need_sd = 1; else s->need_distinct = 1;
        }
      }
      return push_explain(run, ci, level, d->how, "%s: fits, %s, policy %s fills empty ways "
                          "first: misses = distinct lines", lv, why, ops->name);
    }
  }
  int sampled = want_sample(R, level);
  double rate = sampled ? R->opts->sample : 1.0;
  if ((d->stream = get_stream(R, level, ln, sampled)) < 0) return CS_E_NOMEM;
  stream *s = &R->streams[d->stream];
  if (R->opts->three_c) s->need_sd = 1;
  else if (!footer_distinct || sampled) s->need_distinct = 1;
  int how = CS_HOW_SIMULATED;
  const int lru_like = lru_equivalent(ops, l->lines / sets);
  if (R->opts->analytic && R->opts->three_c && sets == 1 && lru_like) /* 5 */
    how = CS_HOW_CURVE;
  d->how = sampled ? CS_HOW_SAMPLED : how;                            /* 6 */
  if (R->opts->analytic && !sampled) {
    if (!R->twins && !(R->twins = cs_map_create(256))) return CS_E_NOMEM;
    int fresh = 0;
    uint64_t *slot = cs_map_upsert(R->twins, cache_key(d->stream, l), R->ncons, &fresh);
    if (!slot) return CS_E_NOMEM;
    const consumer *t = fresh ? NULL : &R->cons[*slot];
    if (t && t->stream == (size_t)d->stream && same_cache(&t->cfg, l)) {
      d->consumer = (long)*slot;              /* same stream: same level */
      return push_explain(run, ci, level, d->how, "%s: the same cache as config '%s' has "
                          "here, on the same reads: simulated once for both", lv,
                          R->configs[t->config].name);
    }
  }
  d->consumer = (long)R->ncons;
  cs_status st = add_consumer(R, ci, level, how, d->stream, l, rate);
  if (!st && !sampled && how == CS_HOW_SIMULATED && R->opts->analytic &&
      lru_like && l->index == CS_INDEX_LOW && is_pow2(sets) &&
      __builtin_ctzll(sets) <= CS_AA_MAX_LOG2 && l->lines / sets <= CS_AA_MAX_WAYS) {
    R->cons[d->consumer].aa_candidate = 1;
    R->streams[d->stream].aa_users++;
  }
  if (!st) R->cons[d->consumer].explain = run->nexplain;
  for (int g = 0; sampled && !st && g < CS_SAMPLE_GROUPS; g++) {
    long rs = R->streams[d->stream].rep[g];
    stream *r = &R->streams[rs];
    r->need_sd = R->streams[d->stream].need_sd && how == CS_HOW_CURVE;
    d->rep[g] = (long)R->ncons;
    st = add_consumer(R, ci, level, how, rs, l, rate / CS_SAMPLE_GROUPS);
  }
  if (st == CS_E_GEOMETRY)
    return cs_fail(diag, st, "config '%s': %s: policy %s cannot have %" PRIu64 " ways",
                   cf->name, lv, ops->name, l->lines / sets);
  if (st) return cs_fail(diag, st, "config '%s': %s: %s", cf->name, lv, cs_strerror(st));
  const consumer *c = &R->cons[d->consumer];
  uint64_t cs_sets = cs_level_sets(&c->cfg);
  if (how == CS_HOW_CURVE)
    return push_explain(run, ci, level, d->how, "%s: fully associative %s%s, read off the "
                        "stack-distance histogram computed for the 3C split%s", lv, ops->name,
                        lru_note(ops, l->lines), sampled ? ", on a spatial sample" : "");
  if (sampled)
    return push_explain(run, ci, level, d->how, "%s: sampled at rate %g (footprint >= %" PRIu64
                        "), simulated as %" PRIu64 " sets x %" PRIu64 " ways, %s, %u-node lines",
                        lv, rate, R->opts->sample_exact_below, cs_sets, c->cfg.lines / cs_sets,
                        ops->name, ln);
  return push_explain(run, ci, level, d->how, "%s: simulated, %" PRIu64 " sets x %" PRIu64
                      " ways, %s, %u-node lines", lv, sets, l->lines / sets, ops->name, ln);
}

/* After planning: where a stream has CS_AA_MIN_GROUP or more LRU
** candidates (lru_equivalent), give it one all-associativity pass sized for
** all of them and let them read their misses off it instead of replaying a
** cache each.  Then a stream builds next-use tables only if a cache that
** is still replayed needs them (an OPT level of one way may have gone to
** the pass). */
static cs_status group_aa(runner *R) {
  for (size_t i = 0; i < R->ncons; i++) {
    consumer *c = &R->cons[i];
    stream *s = &R->streams[c->stream];
    if (!c->aa_candidate || s->aa_users < CS_AA_MIN_GROUP) continue;
    uint64_t sets = cs_level_sets(&c->cfg);
    unsigned k = (unsigned)__builtin_ctzll(sets), w = (unsigned)(c->cfg.lines / sets);
    if (k > s->aa_log2) s->aa_log2 = k;
    if (w > s->aa_ways) s->aa_ways = w;
    if (w > s->aa_lw[k]) s->aa_lw[k] = w;
    c->aa = 1;
    c->how = CS_HOW_CURVE;
    /* The rows still say `simulated`: the pass is an exact replay of every
    ** one of these caches, and a row's `how` must not depend on which other
    ** configs share its run. */
    cs_explain *e = &R->run->explain[c->explain];
    char lv[16];
    snprintf(lv, sizeof lv, c->level < 0 ? "unified" : "depth %d", c->level);
    const cs_policy_ops *ops = cs_level_policy(&c->cfg);
    snprintf(e->why, sizeof e->why, "%s: %s%s, %" PRIu64 " sets x %u ways, read off the "
             "all-associativity pass shared by %u levels of this stream", lv, ops->name,
             lru_note(ops, w), sets, w, s->aa_users);
  }
  for (size_t i = 0; i < R->nstreams; i++) R->streams[i].need_next = 0;
  for (size_t i = 0; i < R->ncons; i++) {
    const consumer *c = &R->cons[i];
    if (c->how == CS_HOW_SIMULATED && c->cfg.policy && (c->cfg.policy->flags & CS_POL_NEXT_USE))
      R->streams[c->stream].need_next = 1;
  }
  return CS_OK;
}

/* After planning: the block size, the caller's, or by the state of the
** caches that will be replayed (see CS_BLOCK): past CS_BLOCK_STATE, the
** largest power of two up to CS_BLOCK_BIG whose streams take no more
** memory than the caches do, so that big blocks at most double a run's
** memory.  A read goes to the streams of its depth (and the unified
** ones), 8 bytes in each, 16 with stack distances; the bound is the
** depth whose streams take most, as if every read were there. */
static void pick_block(runner *R) {
  R->block = CS_BLOCK;
  if (R->opts->block) {
    R->block = R->opts->block;
    return;
  }
  uint64_t bytes = 0, per_read = 0;
  for (size_t i = 0; i < R->ncons; i++)
    if (R->cons[i].how == CS_HOW_SIMULATED) bytes += cs_cache_state_bytes(&R->cons[i].cfg);
  for (unsigned d = 0; d < R->depth; d++) {
    uint64_t b = 0;
    for (size_t i = 0; i < R->nstreams; i++)
      if (R->streams[i].level < 0 || R->streams[i].level == (int)d)
        b += R->streams[i].need_sd ? 16 : 8;
    if (b > per_read) per_read = b;
  }
  if (bytes <= CS_BLOCK_STATE || !per_read) return;
  while (R->block < CS_BLOCK_BIG && (uint64_t)R->block * 2 * per_read <= bytes) R->block *= 2;
}

/* ---------------------------------------------------------------------- */
/* The pass                                                               */
/* ---------------------------------------------------------------------- */

/* Room for n entries in a stream's buffers (through fmt_grow: a big
** block's 8 MB a stream come in huge pages). */
static cs_status stream_reserve(stream *s, size_t n) {
  if (n <= s->cap) return CS_OK;
  size_t cb = s->cap, cd = s->cap;
  if (fmt_grow((void **)&s->buf, &cb, n, sizeof *s->buf)) return CS_E_NOMEM;
  if (s->need_sd && fmt_grow((void **)&s->dist, &cd, n, sizeof *s->dist)) return CS_E_NOMEM;
  s->cap = cb;
  return CS_OK;
}

/* Reset a stream's per-unit state (keeping its buffers). */
static cs_status stream_reset(stream *s, unsigned depth, uint64_t footprint_hint) {
  s->n = 0;
  s->kept = s->base = 0;
  s->cold = 0;
  s->hist_len = 0;
  cs_sd_free(s->sd);
  s->sd = NULL;
  if (s->need_sd && !(s->sd = cs_sd_create(footprint_hint))) return CS_E_NOMEM;
  if (s->need_distinct) {
    if (!s->seen && !(s->seen = cs_map_create(footprint_hint))) return CS_E_NOMEM;
    cs_map_clear(s->seen);
  }
  cs_aa_free(s->aa);
  s->aa = NULL;
  if (s->aa_ways) {
    unsigned top = s->level >= 0 ? (unsigned)s->level : depth - 1;  /* unified: every depth */
    if (!(s->aa = cs_aa_create_levels(s->aa_log2 + 1, s->aa_lw, cs_max_line(top, s->line_nodes))))
      return CS_E_NOMEM;
    /* A filter of first accesses sized by the footprint (without one the
    ** pass is as exact, only slower). */
    (void)cs_aa_expect(s->aa, footprint_hint);
  }
  return CS_OK;
}

/* Job kind 2: feed a stream's block to its all-associativity pass. */
static void aa_job(stream *s) {
  cs_aa_access_n(s->aa, s->buf, NULL, s->n);
}

/* Job kind 0: feed a stream's chunk to its stack-distance engine (or its
** distinct-line set). */
static cs_status stream_job(stream *s) {
  if (s->sd) {
    cs_sd_access_n(s->sd, s->buf, s->n, s->dist);
    if (cs_sd_failed(s->sd)) return CS_E_NOMEM;
    for (size_t i = 0; i < s->n; i++) {
      uint64_t d = s->dist[i];
      if (d == CS_SD_COLD) { s->cold++; continue; }
      if (d >= s->hist_cap) {
        uint64_t cap = s->hist_cap ? s->hist_cap : 1024;
        while (cap <= d) cap *= 2;
        uint64_t *p = realloc(s->hist, cap * sizeof *p);
        if (!p) return CS_E_NOMEM;
        memset(p + s->hist_cap, 0, (cap - s->hist_cap) * sizeof *p);
        s->hist = p;
        s->hist_cap = cap;
      }
      if (d >= s->hist_len) {
        memset(s->hist + s->hist_len, 0, (d + 1 - s->hist_len) * sizeof *s->hist);
        s->hist_len = d + 1;
      }
      s->hist[d]++;
    }
  } else if (s->seen) {
    for (size_t i = 0; i < s->n; i++) {
      int fresh = 0;
      if (!cs_map_upsert(s->seen, s->buf[i], 0, &fresh)) return CS_E_NOMEM;
      s->cold += (uint64_t)fresh;
    }
  }
  return CS_OK;
}

static uint64_t fa_misses(const stream *s, uint64_t capacity);

/* Misses of a consumer so far: its cache's, or read off its stream's
** histogram. */
static uint64_t consumer_misses(const runner *R, const consumer *c) {
  const stream *s = &R->streams[c->stream];
  if (c->aa) {
    uint64_t sets = cs_level_sets(&c->cfg);
    unsigned k = (unsigned)__builtin_ctzll(sets), w = (unsigned)(c->cfg.lines / sets);
    return cs_aa_misses(s->aa)[k * s->aa_ways + (w - 1)];
  }
  if (c->how == CS_HOW_CURVE) return fa_misses(s, c->cfg.lines);
  return c->cache->misses;
}

/* Fully associative LRU misses of C lines from a stream's histogram, once
** hist_to_tails() has run: cold + reuses at distance >= C, in O(1) however
** many configs ask.  (Cut repeats are at distance 0: hits for any C >= 1.) */
static uint64_t fa_misses(const stream *s, uint64_t capacity) {
  return s->cold + (capacity < s->hist_len ? s->hist[capacity] : 0);
}

/* At a unit's end, after the counts are checked: turn the histogram into
** its suffix sums, hist[k] = reuses at distance >= k, for fa_misses.  The
** next unit's stream_reset starts the histogram over. */
static void hist_to_tails(stream *s) {
  uint64_t run = 0;
  for (uint64_t k = s->hist_len; k-- > 0;) {
    run += s->hist[k];
    s->hist[k] = run;
  }
}

static void consumer_job(runner *R, consumer *c) {
  if (c->how != CS_HOW_SIMULATED) return;
  stream *s = &R->streams[c->stream];
  const uint64_t *next = s->next ? s->next + s->base : NULL;
  c->cache->ops->run(c->cache, s->buf, next, s->base, s->n);
}

/* Take jobs off the queue until it is empty. */
static void drain_jobs(runner *R) {
  for (;;) {
    size_t j = __atomic_fetch_add(&R->next_job, 1, __ATOMIC_RELAXED);
    if (j >= R->njobs) break;
    job *jb = &R->jobs[j];
    if (jb->kind == 0) {
      if (stream_job(&R->streams[jb->index])) R->failed = 1;
    } else if (jb->kind == 2) {
      aa_job(&R->streams[jb->index]);
    } else {
      consumer_job(R, &R->cons[jb->index]);
    }
  }
}

/* A pool thread: wait until the pool is complete (the barriers are sized
** by the threads that did start), then, per block, wait at the start
** barrier, drain the jobs, and meet at the end barrier; leave when the
** runner says so. */
static void *pool_main(void *arg) {
  runner *R = arg;
  pthread_mutex_lock(&R->ready_lock);
  while (!R->ready) pthread_cond_wait(&R->ready_cond, &R->ready_lock);
  pthread_mutex_unlock(&R->ready_lock);
  for (;;) {
    pthread_barrier_wait(&R->start);
    if (R->quit) break;
    drain_jobs(R);
    pthread_barrier_wait(&R->end);
  }
  return NULL;
}

/* Step 3: run every job of the block.  Stream jobs and cache jobs read the
** streams' buffers and write disjoint state, so any order is right. */
static void run_jobs(runner *R) {
  R->next_job = 0;
  if (!R->pool_size) { drain_jobs(R); return; }
  pthread_barrier_wait(&R->start);
  drain_jobs(R);
  pthread_barrier_wait(&R->end);
}

/* Start up to threads - 1 helper threads (the caller's thread is one more
** worker).  A thread that cannot be created only makes the pool smaller. */
static void pool_start(runner *R, unsigned threads) {
  if (threads > CS_MAX_THREADS) threads = CS_MAX_THREADS;
  if (threads <= 1 || R->njobs <= 1) return;
  pthread_mutex_init(&R->ready_lock, NULL);
  pthread_cond_init(&R->ready_cond, NULL);
  R->sync = 1;
  for (unsigned t = 0; t + 1 < threads; t++) {
    if (pthread_create(&R->tid[t], NULL, pool_main, R)) break;
    R->pool_size = t + 1;
  }
  if (R->pool_size) {
    pthread_barrier_init(&R->start, NULL, R->pool_size + 1);
    pthread_barrier_init(&R->end, NULL, R->pool_size + 1);
  }
  pthread_mutex_lock(&R->ready_lock);
  R->ready = 1;
  pthread_cond_broadcast(&R->ready_cond);
  pthread_mutex_unlock(&R->ready_lock);
}

static void pool_stop(runner *R) {
  if (R->pool_size) {
    R->quit = 1;
    pthread_barrier_wait(&R->start);
    for (unsigned t = 0; t < R->pool_size; t++) pthread_join(R->tid[t], NULL);
    pthread_barrier_destroy(&R->start);
    pthread_barrier_destroy(&R->end);
  }
  if (R->sync) {
    pthread_mutex_destroy(&R->ready_lock);
    pthread_cond_destroy(&R->ready_cond);
  }
  R->pool_size = 0;
  R->sync = 0;
}

/* Build R->route: for each depth, the root streams (not replicates) that
** read its codes; done once the plan is complete. */
static void build_routes(runner *R) {
  R->simple = 1;
  for (size_t i = 0; i < R->nstreams; i++) R->simple &= !R->streams[i].sampled;
  /* split_simple keeps one write position per depth, so no stream may be
  ** fed by two depths: a unified stream (every depth) takes the general
  ** loop. */
  for (int ln = 0; ln < 2; ln++)
    for (int smp = 0; smp < 2; smp++)
      if (R->level_stream[CS_MAX_LEVELS][ln][smp] >= 0) R->simple = 0;
  for (unsigned d = 0; d < R->depth; d++) {
    int k = 0;
    for (int which = 0; which < 2; which++) {
      unsigned row = which ? CS_MAX_LEVELS : d;
      for (int ln = 0; ln < 2; ln++)
        for (int smp = 0; smp < 2; smp++)
          if (R->level_stream[row][ln][smp] >= 0) R->route[d][k++] = R->level_stream[row][ln][smp];
    }
    R->route[d][k] = -1;
    R->simple &= k <= 1;
  }
  R->uncut = R->simple;
  for (size_t i = 0; i < R->nstreams; i++) {
    const stream *s = &R->streams[i];
    R->uncut &= !s->need_sd && !s->need_distinct && !s->need_next;
  }
}

/* Route code to root stream si: the stream's line of it, unless it is the
** third or later read in a row of the stream's line (collapsed), or the stream is sampled and the
** line's hash is over the threshold; a kept sampled line also goes to the
** replicate its hash names (collapsed there too).  `last` is the per-stream
** collapse state.  Writes the receiving streams to out[] and returns how
** many (0..2). */
static inline int route_line(const runner *R, long si, uint64_t code, uint64_t *last,
                             uint8_t *again, uint64_t *line_out, long out[2]) {
  const stream *s = &R->streams[si];
  uint64_t line = s->line_nodes == 8 ? code >> 3 : code;
  if (line == last[si] && again[si]) return 0;
  again[si] = line == last[si];
  last[si] = line;
  *line_out = line;
  out[0] = si;
  if (!s->sampled) return 1;
  uint64_t h = cs_mix64(line ^ R->opts->sample_seed);
  if ((h >> 40) >= R->threshold) return 0;
  long r = s->rep[h & (CS_SAMPLE_GROUPS - 1)];
  if (line == last[r] && again[r]) return 1;
  again[r] = line == last[r];
  last[r] = line;
  out[1] = r;
  return 2;
}

/* Depth of a node code from its count of leading zeros (63 - clz) / 3,
** as a table: the division is on the hottest loop. */
static const uint8_t depth_of_clz[64] = {
  21, 20, 20, 20, 19, 19, 19, 18, 18, 18, 17, 17, 17, 16, 16, 16,
  15, 15, 15, 14, 14, 14, 13, 13, 13, 12, 12, 12, 11, 11, 11, 10,
  10, 10,  9,  9,  9,  8,  8,  8,  7,  7,  7,  6,  6,  6,  5,  5,
   5,  4,  4,  4,  3,  3,  3,  2,  2,  2,  1,  1,  1,  0,  0,  0};

/* Step 2's fast inner loop, when every depth feeds at most one stream and
** no stream is sampled (R->simple): each read is appended branch-free to
** its depth's buffer (or to the sink, for depths nobody reads), and the
** buffer's count advances unless the read is the third or later in a row
** of one line. */
static cs_status split_simple(runner *R, const uint64_t *codes, size_t n, uint64_t *per_depth) {
  uint64_t *bp[CS_MAX_LEVELS + 1];
  size_t cnt[CS_MAX_LEVELS + 1];
  uint64_t last[CS_MAX_LEVELS + 1];
  uint64_t again[CS_MAX_LEVELS + 1];
  unsigned sh[CS_MAX_LEVELS + 1];
  uint64_t pd[CS_MAX_LEVELS + 1] = {0};
  for (unsigned d = 0; d <= CS_MAX_LEVELS; d++) {
    long si = d < R->depth ? R->route[d][0] : -1;
    bp[d] = si >= 0 ? R->streams[si].buf : R->sink;
    sh[d] = si >= 0 && R->streams[si].line_nodes == 8 ? 3 : 0;
    last[d] = si >= 0 ? R->last[si] : CS_NO_LINE;
    again[d] = si >= 0 ? R->again[si] : 0;
    cnt[d] = 0;
  }
  for (size_t i = 0; i < n; i++) {
    uint64_t code = codes[i];
    unsigned d = depth_of_clz[__builtin_clzll(code | 1)];
    pd[d]++;
    uint64_t line = code >> sh[d];
    uint64_t same = line == last[d];
    bp[d][cnt[d]] = line;
    cnt[d] += !(same & again[d]);
    again[d] = same;
    last[d] = line;
  }
  for (unsigned d = 0; d <= CS_MAX_LEVELS; d++) {
    if (pd[d] && d >= R->depth) return CS_E_TRACE;  /* the reader checks; be safe */
    if (d < R->depth) per_depth[d] += pd[d];
    long si = d < R->depth ? R->route[d][0] : -1;
    if (si < 0) continue;
    R->streams[si].n = cnt[d];
    R->last[si] = last[d];
    R->again[si] = (uint8_t)again[d];
  }
  return CS_OK;
}

/* Step 2's inner loop when, beyond R->simple, no stream feeds stack
** distances, a distinct count or next uses (R->uncut).  Cutting runs (the
** essay) saves work for those consumers, whose step is dear; a cache's
** engine takes a repeat of the line it just saw in a few nanoseconds, and
** the all-associativity pass skips one outright, which together cost less
** than the cut's own bookkeeping per read (a state chain per depth through
** memory: 1.7 ns against 0.9 here on the benchmark trace; the one-config
** and LRU-batch figures of results/bench/cachesim.md gained about 20% and
** 4%).  So the streams get every read and the loop only moves codes: one
** write position per count of leading zeros (a node of depth d has its
** leading one at bit 3d), which is also how reads are counted per depth.
** Slots of depths nobody reads, and of counts that no valid code has,
** write to the sink. */
static cs_status split_uncut(runner *R, const uint64_t *codes, size_t n, uint64_t *per_depth) {
  uint64_t *at[64], *from[64];
  unsigned sh[64];
  for (unsigned z = 0; z < 64; z++) {
    unsigned d = (63 - z) / 3;
    long si = (63 - z) % 3 == 0 && d < R->depth && d < CS_MAX_LEVELS ? R->route[d][0] : -1;
    at[z] = from[z] = si >= 0 ? R->streams[si].buf : R->sink;
    sh[z] = si >= 0 && R->streams[si].line_nodes == 8 ? 3 : 0;
  }
  for (size_t i = 0; i < n; i++) {
    uint64_t code = codes[i];
    unsigned z = (unsigned)__builtin_clzll(code | 1);
    uint64_t *p = at[z];
    *p = code >> sh[z];
    at[z] = p + 1;
  }
  for (unsigned z = 0; z < 64; z++) {
    size_t k = (size_t)(at[z] - from[z]);
    unsigned d = (63 - z) / 3;
    if (k && ((63 - z) % 3 || d >= R->depth)) return CS_E_TRACE;  /* the reader checks */
    if (!k) continue;
    per_depth[d] += k;
    long si = R->route[d][0];
    if (si >= 0) R->streams[si].n = k;
  }
  return CS_OK;
}

/* Step 2's inner loop: append codes[0..n) to the streams (route_line) and
** count reads per depth.  The streams' buffers hold one block. */
static cs_status split_block(runner *R, const uint64_t *codes, size_t n, uint64_t *per_depth) {
  for (size_t i = 0; i < R->nstreams; i++) {
    stream *s = &R->streams[i];
    s->base += s->n;
    s->n = 0;
    cs_status st = stream_reserve(s, R->block);   /* once: n <= block */
    if (st) return st;
  }
  if (R->simple) {
    cs_status st = R->uncut ? split_uncut(R, codes, n, per_depth)
                            : split_simple(R, codes, n, per_depth);
    for (size_t i = 0; i < R->nstreams; i++) R->streams[i].kept += R->streams[i].n;
    return st;
  }
  for (size_t i = 0; i < n; i++) {
    uint64_t code = codes[i];
    unsigned d = fmt_morton_depth(code);
    if (d >= R->depth) return CS_E_TRACE;      /* the reader checks; be safe */
    per_depth[d]++;
    for (const long *p = R->route[d]; *p >= 0; p++) {
      long to[2];
      uint64_t line;
      int k = route_line(R, *p, code, R->last, R->again, &line, to);
      for (int j = 0; j < k; j++) {
        stream *s = &R->streams[to[j]];
        s->buf[s->n++] = line;
      }
    }
  }
  for (size_t i = 0; i < R->nstreams; i++) R->streams[i].kept += R->streams[i].n;
  return CS_OK;
}

/* Step 1: next-use tables of the unit's OPT streams, by one backward walk
** over its chunks.  Runs of a line collapse the same way backwards as
** forwards and the sample keeps the same lines, so the walk sees each
** stream's collapsed sequence reversed.  Element j of a reversed stream is
** given the reversed index of the next (later) use of its line; at the end
** each table is turned around into forward indices. */
static cs_status build_next_use(runner *R, uint32_t unit, fmt_decoder *dec, cs_diag *diag) {
  size_t first, count;
  fmt_tr_unit_chunks(R->r, unit, &first, &count);
  int any = 0;
  for (size_t i = 0; i < R->nstreams; i++) any |= R->streams[i].need_next;
  if (!any) return CS_OK;
  cs_map **lastuse = calloc(R->nstreams, sizeof *lastuse);
  uint64_t *cap = calloc(R->nstreams, sizeof *cap);
  uint64_t *prev = malloc(R->nstreams * sizeof *prev);
  uint8_t *again = calloc(R->nstreams, 1);
  cs_status st = lastuse && cap && prev && again ? CS_OK : CS_E_NOMEM;
  for (size_t i = 0; i < R->nstreams && !st; i++) {
    stream *s = &R->streams[i];
    s->next_len = 0;
    prev[i] = CS_NO_LINE;
    if (s->need_next && !(lastuse[i] = cs_map_create(1024))) st = CS_E_NOMEM;
  }
  for (size_t k = count; k-- > 0 && !st;) {
    fmt_chunk ch;
    fmt_error fe;
    memset(&fe, 0, sizeof fe);
    if (fmt_tr_decode(R->r, first + k, dec, &ch, &fe)) {
      char buf[200];
      st = cs_fail(diag, CS_E_TRACE, "%s", fmt_error_format(&fe, buf, sizeof buf));
      break;
    }
    for (uint32_t j = ch.access_count; j-- > 0 && !st;) {
      uint64_t code = ch.codes[j];
      unsigned d = fmt_morton_depth(code);
      if (d >= R->depth) { st = CS_E_TRACE; break; }
      for (const long *p = R->route[d]; *p >= 0 && !st; p++) {
        long to[2];
        uint64_t line;
        int nto = route_line(R, *p, code, prev, again, &line, to);
        for (int q = 0; q < nto; q++) {
          stream *s = &R->streams[to[q]];
          if (!s->need_next) continue;
          if (s->next_len == cap[to[q]]) {
            uint64_t nc = cap[to[q]] ? 2 * cap[to[q]] : 4096;
            uint64_t *np = realloc(s->next, nc * sizeof *np);
            if (!np) { st = CS_E_NOMEM; break; }
            s->next = np;
            cap[to[q]] = nc;
          }
          uint64_t *slot = cs_map_upsert(lastuse[to[q]], line, UINT64_MAX, NULL);
          if (!slot) { st = CS_E_NOMEM; break; }
          s->next[s->next_len] = *slot;              /* reversed index or none */
          *slot = s->next_len++;
        }
      }
    }
  }
  for (size_t i = 0; i < R->nstreams; i++) {
    stream *s = &R->streams[i];
    if (!st && s->need_next) {
      uint64_t n = s->next_len;
      for (uint64_t a = 0, b = n ? n - 1 : 0; a < b; a++, b--) {
        uint64_t t = s->next[a]; s->next[a] = s->next[b]; s->next[b] = t;
      }
      for (uint64_t a = 0; a < n; a++)
        if (s->next[a] != UINT64_MAX) s->next[a] = n - 1 - s->next[a];
    }
    if (lastuse) cs_map_free(lastuse[i]);
  }
  free(lastuse);
  free(cap);
  free(prev);
  free(again);
  return st;
}

/* The how of a sum of rows: the least exact of its parts, ranked empty <
** the analytic decisions < curve < simulated < sampled. */
static int how_rank(int h) {
  switch (h) {
  case CS_HOW_EMPTY: return 0;
  case CS_HOW_CURVE: return 2;
  case CS_HOW_SIMULATED: return 3;
  case CS_HOW_SAMPLED: return 4;
  default: return 1;
  }
}
static int less_exact(int a, int b) { return how_rank(b) > how_rank(a) ? b : a; }

/* Step 4: the rows of unit u, from the decisions and the counters. */
static void unit_rows(runner *R, uint32_t u) {
  const fmt_unit_stats *us = fmt_tr_unit_stats(R->r, u);
  for (size_t ci = 0; ci < R->nconfigs; ci++) {
    const cs_config *cf = &R->configs[ci];
    cs_result *rows = &R->unit_rows[ci * R->levels];
    memset(rows, 0, R->levels * sizeof *rows);
    unsigned nlev = cf->unified ? 1 : R->depth;
    for (unsigned lv = 0; lv < nlev; lv++) {
      const decision *d = &R->dec[ci * R->depth + lv];
      cs_result *row = &rows[lv];
      int level = cf->unified ? CS_LEVEL_UNIFIED : (int)lv;
      const cs_level_cfg *l = d->cfg;
      const stream *s = d->stream >= 0 ? &R->streams[d->stream] : NULL;
      row->config = ci;
      row->unit = (int)u;
      row->level = level;
      row->how = d->how;
      row->accesses = level < 0 ? us->accesses : us->level_accesses[lv];
      row->naive_reads = row->accesses;
      uint64_t distinct = s ? s->cold : us->level_footprint[lv];
      int distinct_known = s ? (s->sd != NULL || s->seen != NULL) : 1;
      uint64_t lines = l ? l->lines : 0;
      switch (d->how) {
      case CS_HOW_EMPTY:
        row->three_c = 1;
        break;
      case CS_HOW_BYPASS:
        row->misses = row->accesses;
        row->compulsory = level < 0 ? 0 : us->level_footprint[lv];
        row->capacity = (int64_t)(row->misses - row->compulsory);
        row->three_c = level >= 0;
        break;
      case CS_HOW_INFINITE:
      case CS_HOW_FITS:
        row->misses = distinct;
        row->compulsory = distinct;
        row->three_c = distinct_known;
        break;
      case CS_HOW_CURVE: {
        const consumer *c = &R->cons[d->consumer];
        row->misses = consumer_misses(R, c);
        if (s->sd) {
          row->compulsory = s->cold;
          row->capacity = (int64_t)(fa_misses(s, lines) - s->cold);
          row->three_c = 1;
        } else if (distinct_known) {
          row->compulsory = distinct;
        }
        break;
      }
      case CS_HOW_SAMPLED: {
        /* SHARDS: a cache scaled to the rate ran on the sample; its counts
        ** over the rate estimate the whole stream's.  The error is the
        ** spread of the replicates' hit rates over sqrt(their number). */
        const consumer *c = &R->cons[d->consumer];
        double est = (double)consumer_misses(R, c) / c->rate;
        if (est > (double)row->accesses) est = (double)row->accesses;
        row->misses = (uint64_t)(est + 0.5);
        if (s->sd) {
          double fa = (double)fa_misses(s, c->cfg.lines) / c->rate;
          row->compulsory = (uint64_t)((double)s->cold / c->rate + 0.5);
          if (row->compulsory > row->misses) row->compulsory = row->misses;
          row->capacity = (int64_t)(fa + 0.5) - (int64_t)row->compulsory;
          row->three_c = 1;
        }
        double sum = 0, sum2 = 0;
        for (int g = 0; g < CS_SAMPLE_GROUPS; g++) {
          const consumer *cg = &R->cons[d->rep[g]];
          double p = 1.0 - (double)consumer_misses(R, cg) / cg->rate / (double)row->accesses;
          sum += p;
          sum2 += p * p;
        }
        double mean = sum / CS_SAMPLE_GROUPS;
        double var = (sum2 - CS_SAMPLE_GROUPS * mean * mean) / (CS_SAMPLE_GROUPS - 1);
        row->error = var > 0 ? sqrt(var / CS_SAMPLE_GROUPS) : 0.0;
        break;
      }
      default: {
        const consumer *c = &R->cons[d->consumer];
        /* Collapsed repeats are hits the cache never saw. */
        row->misses = consumer_misses(R, c);
        if (s->sd) {
          uint64_t fa = fa_misses(s, lines);
          row->compulsory = s->cold;
          row->capacity = (int64_t)(fa - s->cold);
          row->three_c = 1;
        } else if (distinct_known) {
          row->compulsory = distinct;
        }
        break;
      }
      }
      /* A unit that reads nothing here has nothing to decide. */
      if (row->accesses == 0) row->how = CS_HOW_EMPTY;
      row->hits = row->accesses - row->misses;
      row->conflict = (int64_t)row->misses - (int64_t)row->compulsory - row->capacity;
      if (!row->three_c) row->capacity = row->conflict = 0;
      row->osm_reads = row->misses;
      uint32_t ln = l && l->kind != CS_KIND_BYPASS && l->line_nodes == 8 ? 8 : 1;
      row->osm_bytes = (double)row->osm_reads * 2.0 * ln;
      row->cache_bytes = l && l->kind == CS_KIND_CACHE
                             ? (double)l->lines * (l->tag_bits + l->data_bits) / 8.0 : 0;
    }
    /* The unit's total row. */
    cs_result *t = &rows[R->depth];
    t->config = ci;
    t->unit = (int)u;
    t->level = CS_LEVEL_TOTAL;
    t->three_c = 1;
    t->how = CS_HOW_EMPTY;
    double var = 0;
    for (unsigned lv = 0; lv < nlev; lv++) {
      const cs_result *r = &rows[lv];
      var += (r->error * (double)r->accesses) * (r->error * (double)r->accesses);
      t->accesses += r->accesses;
      t->hits += r->hits;
      t->misses += r->misses;
      t->compulsory += r->compulsory;
      t->capacity += r->capacity;
      t->conflict += r->conflict;
      t->three_c &= r->three_c;
      t->osm_reads += r->osm_reads;
      t->naive_reads += r->naive_reads;
      t->osm_bytes += r->osm_bytes;
      t->cache_bytes += r->cache_bytes;
      t->how = less_exact(t->how, r->how);
    }
    t->error = t->accesses ? sqrt(var) / (double)t->accesses : 0.0;
  }
}

/* Sum row b into a (same config and level). */
static void add_row(cs_result *a, const cs_result *b) {
  double va = a->error * (double)a->accesses, vb = b->error * (double)b->accesses;
  a->accesses += b->accesses;
  a->error = a->accesses ? sqrt(va * va + vb * vb) / (double)a->accesses : 0.0;
  a->hits += b->hits;
  a->misses += b->misses;
  a->compulsory += b->compulsory;
  a->capacity += b->capacity;
  a->conflict += b->conflict;
  a->three_c &= b->three_c;
  a->osm_reads += b->osm_reads;
  a->naive_reads += b->naive_reads;
  a->osm_bytes += b->osm_bytes;
  a->how = less_exact(a->how, b->how);
}

/* ---------------------------------------------------------------------- */
/* The shared L2                                                          */
/* ---------------------------------------------------------------------- */

/* One private cache of the L2 replay: a real cache, or a set of the lines
** seen (infinite), or nothing (bypass). */
typedef struct l1c {
  int kind;                      /* cs_kind */
  uint32_t line_nodes;
  cs_cache *cache;               /* kind cache */
  cs_map *seen;                  /* kind infinite */
} l1c;

static cs_status l1c_make(l1c *x, const cs_level_cfg *l) {
  memset(x, 0, sizeof *x);
  x->kind = l->kind;
  x->line_nodes = l->line_nodes == 8 ? 8 : 1;
  if (l->kind == CS_KIND_CACHE) return cs_cache_create(l, &x->cache);
  if (l->kind == CS_KIND_INFINITE && !(x->seen = cs_map_create(1024))) return CS_E_NOMEM;
  return CS_OK;
}

static void l1c_free(l1c *x) {
  cs_cache_free(x->cache);
  cs_map_free(x->seen);
}

/* 1 on a hit; -1 when out of memory. */
static int l1c_access(l1c *x, uint64_t code) {
  uint64_t line = cs_line_of(code, x->line_nodes);
  if (x->kind == CS_KIND_CACHE) return x->cache->ops->access(x->cache, line);
  if (x->kind == CS_KIND_INFINITE) {
    int fresh = 0;
    if (!cs_map_upsert(x->seen, line, 0, &fresh)) return -1;
    return !fresh;
  }
  return 0;
}

/* The L2 replay of config ci, after the main pass.  The L2 is shared, so
** what it sees depends on how the units' misses interleave; the model
** (cachesim/README.md) is round-robin by ray: ray 0 of unit 0, ray 0 of
** unit 1, ..., ray 0 of unit K-1, then ray 1 of each unit, and so on; a
** unit whose rays are done drops out.  Each read goes through the unit's
** private cache of its depth (replayed again here, read by read, with
** exactly the misses of the main pass) and, on a miss, to the L2.
**   1. make every unit's private caches, the L2, and one decoder per unit;
**   2. walk the rays round-robin, one decoded chunk per unit at a time;
**   3. fill rows[u] (unit u's requests to the L2) and rows[units] (all),
**      with the 3C split of the L2 from its stack distances. */
static cs_status l2_pass(runner *R, size_t ci, cs_result *rows, cs_diag *diag) {
  const cs_config *cf = &R->configs[ci];
  const uint32_t K = R->h->units;
  const unsigned D = R->depth, nl = cf->unified ? 1 : D;
  cs_status st = CS_OK;
  l1c *l1 = calloc((size_t)K * nl, sizeof *l1);                        /* 1 */
  fmt_decoder **dec = calloc(K, sizeof *dec);
  fmt_chunk *ch = calloc(K, sizeof *ch);
  size_t *chunk = calloc(K, sizeof *chunk), *left = calloc(K, sizeof *left);
  uint32_t *ray = calloc(K, sizeof *ray);
  l1c l2;
  memset(&l2, 0, sizeof l2);
  cs_sd *sd = NULL;
  uint64_t *hist = NULL, hist_len = 0, cold = 0;
  if (!l1 || !dec || !ch || !chunk || !left || !ray) st = CS_E_NOMEM;
  for (uint32_t u = 0; u < K && !st; u++) {
    for (unsigned d = 0; d < nl && !st; d++)
      st = l1c_make(&l1[u * nl + d], cf->unified ? &cf->unified_cfg : cs_config_level(cf, d));
    if (!st && !(dec[u] = fmt_decoder_create())) st = CS_E_NOMEM;
    fmt_tr_unit_chunks(R->r, u, &chunk[u], &left[u]);
    ch[u].ray_count = 0;
  }
  if (!st) st = l1c_make(&l2, &cf->l2);
  const uint32_t l2ln = l2.line_nodes;
  if (!st && R->opts->three_c && !(sd = cs_sd_create(4096))) st = CS_E_NOMEM;
  for (uint32_t u = 0; u <= K; u++) {
    memset(&rows[u], 0, sizeof rows[u]);
    rows[u].config = ci;
    rows[u].unit = u < K ? (int)u : CS_UNIT_ALL;
    rows[u].level = CS_LEVEL_L2;
    rows[u].how = CS_HOW_SIMULATED;
  }
  for (int active = 1; active && !st;) {                                /* 2 */
    active = 0;
    for (uint32_t u = 0; u < K && !st; u++) {
      while (ray[u] >= ch[u].ray_count && left[u] && !st) {   /* next chunk */
        fmt_error fe;
        memset(&fe, 0, sizeof fe);
        if (fmt_tr_decode(R->r, chunk[u], dec[u], &ch[u], &fe)) {
          char b[200];
          st = cs_fail(diag, CS_E_TRACE, "%s", fmt_error_format(&fe, b, sizeof b));
          break;
        }
        chunk[u]++;
        left[u]--;
        ray[u] = 0;
      }
      if (st) break;
      if (ray[u] >= ch[u].ray_count) continue;   /* unit u is done */
      active = 1;
      const fmt_chunk *c = &ch[u];
      for (uint32_t j = c->ray_start[ray[u]]; j < c->ray_start[ray[u] + 1]; j++) {
        uint64_t code = c->codes[j];
        unsigned d = fmt_morton_depth(code);
        if (d >= D) { st = CS_E_TRACE; break; }
        int hit = l1c_access(&l1[u * nl + (cf->unified ? 0 : d)], code);
        if (hit < 0) { st = CS_E_NOMEM; break; }
        if (hit) continue;
        cs_result *rw = &rows[u];
        rw->accesses++;
        int h2 = l1c_access(&l2, code);
        if (h2 < 0) { st = CS_E_NOMEM; break; }
        rw->hits += (uint64_t)h2;
        if (!sd) continue;
        uint64_t dist = cs_sd_access(sd, cs_line_of(code, l2ln));
        if (dist == CS_SD_COLD) { cold++; continue; }
        if (dist >= hist_len) {
          uint64_t n2 = hist_len ? hist_len : 1024;
          while (n2 <= dist) n2 *= 2;
          uint64_t *p2 = realloc(hist, n2 * sizeof *p2);
          if (!p2) { st = CS_E_NOMEM; break; }
          memset(p2 + hist_len, 0, (n2 - hist_len) * sizeof *p2);
          hist = p2;
          hist_len = n2;
        }
        hist[dist]++;
      }
      ray[u]++;
    }
  }
  if (!st && sd && cs_sd_failed(sd)) st = CS_E_NOMEM;
  if (!st) {                                                           /* 3 */
    cs_result *all = &rows[K];
    for (uint32_t u = 0; u < K; u++) {
      cs_result *rw = &rows[u];
      rw->misses = rw->accesses - rw->hits;
      rw->osm_reads = rw->misses;
      rw->naive_reads = rw->accesses;
      rw->osm_bytes = (double)rw->osm_reads * 2.0 * l2ln;
      all->accesses += rw->accesses;
      all->hits += rw->hits;
    }
    all->misses = all->accesses - all->hits;
    all->osm_reads = all->misses;
    all->naive_reads = all->accesses;
    all->osm_bytes = (double)all->osm_reads * 2.0 * l2ln;
    all->cache_bytes = cf->l2.kind == CS_KIND_CACHE
                           ? (double)cf->l2.lines * (cf->l2.tag_bits + cf->l2.data_bits) / 8.0 : 0;
    /* The 3C split exists for the shared L2 as a whole only. */
    uint64_t fa = cold;
    uint64_t cap = cf->l2.kind == CS_KIND_CACHE ? cf->l2.lines
                 : cf->l2.kind == CS_KIND_INFINITE ? UINT64_MAX : 0;
    for (uint64_t k = cap; k < hist_len; k++) fa += hist[k];
    if (sd) {
      all->compulsory = cold;
      all->capacity = (int64_t)fa - (int64_t)cold;
      all->conflict = (int64_t)all->misses - (int64_t)fa;
      all->three_c = 1;
    }
    if (cf->l2.kind == CS_KIND_BYPASS) all->how = CS_HOW_BYPASS;
    for (uint32_t u = 0; u <= K; u++)
      if (!rows[u].accesses) rows[u].how = CS_HOW_EMPTY;
  }
  for (uint32_t u = 0; l1 && u < K; u++)
    for (unsigned d = 0; d < nl; d++) l1c_free(&l1[u * nl + d]);
  for (uint32_t u = 0; dec && u < K; u++) fmt_decoder_free(dec[u]);
  l1c_free(&l2);
  cs_sd_free(sd);
  free(hist);
  free(l1);
  free(dec);
  free(ch);
  free(chunk);
  free(left);
  free(ray);
  return st;
}

/* Order of the output rows: config, then units in order and the all-units
** rows last, then depths, the unified row, the L2 row and the total row. */
static long row_key_level(int level) {
  return level >= 0 ? level : level == CS_LEVEL_UNIFIED ? 100 : level == CS_LEVEL_L2 ? 200 : 300;
}
static int row_cmp(const void *pa, const void *pb) {
  const cs_result *a = pa, *b = pb;
  if (a->config != b->config) return a->config < b->config ? -1 : 1;
  long ua = a->unit == CS_UNIT_ALL ? 1L << 40 : a->unit;
  long ub = b->unit == CS_UNIT_ALL ? 1L << 40 : b->unit;
  if (ua != ub) return ua < ub ? -1 : 1;
  long la = row_key_level(a->level), lb = row_key_level(b->level);
  return la < lb ? -1 : la > lb;
}

/* Fold the L2 rows of config ci into the run: each total row (per unit and
** all) now counts as OsM reads what misses the L2, and as hits what either
** level served; the all-units total adds the L2's bytes. */
static cs_status l2_merge(cs_run *run, size_t ci, const cs_result *rows, uint32_t K) {
  for (size_t i = 0; i < run->nrows; i++) {
    cs_result *t = &run->rows[i];
    if (t->config != ci || t->level != CS_LEVEL_TOTAL) continue;
    const cs_result *l2 = &rows[t->unit == CS_UNIT_ALL ? K : (uint32_t)t->unit];
    t->hits += l2->hits;
    t->misses = t->accesses - t->hits;
    t->osm_reads = l2->osm_reads;
    t->osm_bytes = l2->osm_bytes;
    if (t->unit == CS_UNIT_ALL) t->cache_bytes += l2->cache_bytes;
    t->three_c = 0;              /* the 3C split is per cache, not per system */
    t->compulsory = 0;
    t->capacity = t->conflict = 0;
    t->how = less_exact(t->how, l2->how);
  }
  for (uint32_t u = 0; u <= K; u++) {
    cs_status st = push_row(run, &rows[u]);
    if (st) return st;
  }
  return CS_OK;
}

/* ---------------------------------------------------------------------- */
/* cs_run_trace                                                           */
/* ---------------------------------------------------------------------- */

void cs_run_opts_default(cs_run_opts *o) {
  memset(o, 0, sizeof *o);
  o->threads = 0;
  o->three_c = 1;
  o->analytic = 1;
  o->sample = 1.0;
  o->sample_exact_below = 65536;
  o->sample_seed = 0;
}

static void runner_free(runner *R) {
  for (size_t i = 0; i < R->nstreams; i++) {
    stream *s = &R->streams[i];
    free(s->buf);
    free(s->dist);
    cs_sd_free(s->sd);
    free(s->hist);
    cs_map_free(s->seen);
    free(s->next);
    cs_aa_free(s->aa);
  }
  free(R->streams);
  for (size_t i = 0; i < R->ncons; i++) cs_cache_free(R->cons[i].cache);
  cs_big_free(R->arena, R->arena_bytes);
  free(R->cons);
  cs_map_free(R->twins);
  free(R->dec);
  free(R->jobs);
  free(R->last);
  free(R->again);
  free(R->sink);
  free(R->unit_rows);
}

/* Invariants at a unit's end (checked under assert): every replayed cache
** saw exactly its stream's cut reads, and no replicate of a sample holds
** more reads than the sample.  (That every histogram counts each of its
** stream's reads once is checked in every build, at the unit's end in
** cs_run_trace: a short count there means the stack-distance pass ran out
** of memory.) */
#ifndef NDEBUG
static int unit_invariants(const runner *R) {
  for (size_t i = 0; i < R->ncons; i++) {
    const consumer *c = &R->cons[i];
    if (c->cache && c->cache->hits + c->cache->misses != R->streams[c->stream].kept) return 0;
  }
  for (size_t i = 0; i < R->nstreams; i++) {
    const stream *s = &R->streams[i];
    for (int g = 0; g < CS_SAMPLE_GROUPS; g++)
      if (s->rep[g] >= 0 && R->streams[s->rep[g]].kept > s->kept) return 0;
  }
  return 1;
}
#endif

/* The caches of the consumers that replay one, at the start of each unit
** (caches are private to a unit): made in one arena for the first unit,
** reset in place for the next ones. */
static cs_status make_caches(runner *R) {
  if (R->arena) {
    for (size_t i = 0; i < R->ncons; i++)
      if (R->cons[i].cache) cs_cache_reset(R->cons[i].cache);
    return CS_OK;
  }
  size_t bytes = 0;
  for (size_t i = 0; i < R->ncons; i++)
    if (R->cons[i].how == CS_HOW_SIMULATED) bytes += cs_cache_block_bytes(&R->cons[i].cfg);
  if (!(R->arena = cs_big_calloc(bytes))) return CS_E_NOMEM;
  R->arena_bytes = bytes;
  char *at = R->arena;
  for (size_t i = 0; i < R->ncons; i++) {
    consumer *c = &R->cons[i];
    if (c->how != CS_HOW_SIMULATED) continue;
    cs_status st = cs_cache_create_in(&c->cfg, at, &c->cache);
    if (st) return st;
    at += c->cache->block_bytes;
  }
  return CS_OK;
}

/* The whole run:
**   1. check every config against the trace's depth;
**   2. plan each (config, level): decide it or give it a consumer;
**   3. for each unit: reset, next-use tables, then decode, split, jobs;
**      check the counts; make the unit's rows;
**   4. sum the units' rows into the CS_UNIT_ALL rows and order the output. */
cs_status cs_run_trace(fmt_trace_reader *r, const cs_config *configs, size_t n,
                       const cs_run_opts *opts, cs_run **out, cs_diag *diag) {
  cs_run_opts defaults;
  if (!opts) { cs_run_opts_default(&defaults); opts = &defaults; }
  *out = NULL;
  if (diag) { diag->status = CS_OK; diag->msg[0] = 0; }
  if (!r || (!configs && n)) return cs_fail(diag, CS_E_ARG, "no trace or configs");
  if (!(opts->sample > 0 && opts->sample <= 1.0))
    return cs_fail(diag, CS_E_VALUE, "sample rate %g is not in (0, 1]", opts->sample);
  if (opts->block > FMT_CHUNK_MAX_ACCESSES)
    return cs_fail(diag, CS_E_VALUE, "block of %" PRIu32 " reads is not in 1..%u", opts->block,
                   (unsigned)FMT_CHUNK_MAX_ACCESSES);
  runner R;
  memset(&R, 0, sizeof R);
  R.r = r;
  R.h = fmt_tr_header(r);
  R.configs = configs;
  R.nconfigs = n;
  R.opts = opts;
  R.depth = R.h->depth;
  R.levels = R.depth + 1;
  memset(R.level_stream, 0xff, sizeof R.level_stream);
  R.threshold = (uint64_t)(opts->sample * (double)(1u << 24) + 0.5);
  cs_run *run = calloc(1, sizeof *run);
  R.run = run;
  cs_status st = run ? CS_OK : CS_E_NOMEM;
  for (size_t ci = 0; ci < n && !st; ci++) {                          /* 1 */
    st = cs_config_check(&configs[ci], R.depth, diag);
    for (unsigned d = 0; !st && configs[ci].has_l2 && d <= R.depth; d++) {
      const cs_level_cfg *l = d == R.depth ? &configs[ci].l2
                            : configs[ci].unified ? &configs[ci].unified_cfg
                            : cs_config_level(&configs[ci], d);
      if (d == R.depth && opts->sample < 1.0)
        st = cs_fail(diag, CS_E_LIMIT, "config '%s': --sample cannot be used with a shared L2 "
                     "(the L2 replay is exact, its private rows would not be)", configs[ci].name);
      else if (l->kind == CS_KIND_CACHE && l->policy && (l->policy->flags & CS_POL_NEXT_USE))
        st = cs_fail(diag, CS_E_LIMIT, "config '%s': policy %s cannot be used with a shared "
                     "L2 (the L2 replay has no next-use times)", configs[ci].name,
                     l->policy->name);
    }
  }
  if (!st) {
    R.dec = calloc(n * R.depth + 1, sizeof *R.dec);
    R.unit_rows = calloc(n * R.levels + 1, sizeof *R.unit_rows);
    if (!R.dec || !R.unit_rows) st = CS_E_NOMEM;
  }
  for (size_t ci = 0; ci < n && !st; ci++) {                          /* 2 */
    if (configs[ci].unified) st = plan_level(&R, ci, -1, diag);
    else
      for (unsigned lv = 0; lv < R.depth && !st; lv++) st = plan_level(&R, ci, (int)lv, diag);
  }
  if (!st) st = group_aa(&R);
  if (!st && !(R.jobs = calloc(2 * R.nstreams + R.ncons + 1, sizeof *R.jobs))) st = CS_E_NOMEM;
  if (!st && !(R.last = malloc((R.nstreams + 1) * sizeof *R.last))) st = CS_E_NOMEM;
  if (!st && !(R.again = calloc(R.nstreams + 1, 1))) st = CS_E_NOMEM;
  if (!st) pick_block(&R);
  if (!st && !(R.sink = malloc(R.block * sizeof *R.sink))) st = CS_E_NOMEM;
  if (!st) build_routes(&R);
  if (!st) {
    for (size_t i = 0; i < R.nstreams; i++)
      if (R.streams[i].need_sd || R.streams[i].need_distinct)
        R.jobs[R.njobs++] = (job){0, i};
    for (size_t i = 0; i < R.nstreams; i++)
      if (R.streams[i].aa_ways) R.jobs[R.njobs++] = (job){2, i};
    for (size_t i = 0; i < R.ncons; i++)
      if (R.cons[i].how == CS_HOW_SIMULATED) R.jobs[R.njobs++] = (job){1, i};
  }
  unsigned threads = opts->threads;
  if (!threads) {
    long nc = sysconf(_SC_NPROCESSORS_ONLN);
    threads = nc > 0 ? (unsigned)nc : 1;
  }
  cs_result *all = !st ? calloc(n * R.levels + 1, sizeof *all) : NULL;
  if (!st && !all) st = CS_E_NOMEM;
  for (size_t i = 0; all && i < n * R.levels; i++) {
    all[i].config = i / R.levels;
    all[i].unit = CS_UNIT_ALL;
    all[i].three_c = 1;
    all[i].how = CS_HOW_EMPTY;
  }
  if (!st) pool_start(&R, threads);
  /* The caller's decoder, warm from earlier runs, or one of our own. */
  fmt_decoder *own = !st && !opts->decoder ? fmt_decoder_create() : NULL;
  fmt_decoder *dec = opts->decoder ? opts->decoder : own;
  if (!st && !dec) st = CS_E_NOMEM;
  for (uint32_t u = 0; u < R.h->units && !st; u++) {                  /* 3 */
    const fmt_unit_stats *us = fmt_tr_unit_stats(r, u);
    st = make_caches(&R);
    for (size_t i = 0; i < R.nstreams && !st; i++) {
      stream *s = &R.streams[i];
      uint64_t hint = s->level >= 0 ? us->level_footprint[s->level] : us->accesses;
      if (hint > us->accesses) hint = us->accesses;
      st = stream_reset(s, R.depth, hint + 16);
      R.last[i] = CS_NO_LINE;
      R.again[i] = 0;
    }
    if (st) break;
    if ((st = build_next_use(&R, u, dec, diag))) break;
    size_t first, count;
    fmt_tr_unit_chunks(r, u, &first, &count);
    uint64_t per_depth[CS_MAX_LEVELS] = {0};
    /* With no stream to fill, every level was decided from the footer
    ** (whose checksum the reader verified): nothing to decode. */
    if (R.nstreams == 0) {
      count = 0;
      memcpy(per_depth, us->level_accesses, sizeof per_depth);
    }
    /* A chunk is decoded a window (about a block of reads, whole rays) at
    ** a time: memory stays at a window however big the chunks are, and
    ** the window is still in the cache when it is split. */
    for (size_t k = first; k < first + count && !st; k++) {
      fmt_chunk ch;
      fmt_error fe;
      memset(&fe, 0, sizeof fe);
      fmt_status fs = fmt_tr_window_begin(r, k, dec, R.block, &fe);
      while (!fs && !st && !(fs = fmt_tr_window_next(r, dec, &ch, &fe)) && ch.ray_count) {
        for (uint32_t b = 0; b < ch.access_count && !st; b += R.block) {
          uint32_t m = ch.access_count - b < R.block ? ch.access_count - b : R.block;
          if ((st = split_block(&R, ch.codes + b, m, per_depth))) break;
          run_jobs(&R);
          if (R.failed) st = CS_E_NOMEM;
        }
      }
      if (fs) {
        char buf[200];
        st = cs_fail(diag, CS_E_TRACE, "%s", fmt_error_format(&fe, buf, sizeof buf));
      }
    }
    if (st) break;
    for (unsigned d = 0; d < R.depth; d++)
      if (per_depth[d] != us->level_accesses[d])
        st = cs_fail(diag, CS_E_TRACE, "unit %" PRIu32 " depth %u: %" PRIu64 " reads decoded "
                     "but the footer says %" PRIu64, u, d, per_depth[d], us->level_accesses[d]);
    for (size_t i = 0; i < R.nstreams && !st; i++) {
      const stream *s = &R.streams[i];
      uint64_t h = s->cold;
      for (uint64_t k = 0; k < s->hist_len; k++) h += s->hist[k];
      if (s->sd && h != s->kept)
        st = cs_fail(diag, CS_E_NOMEM, "out of memory in the stack-distance pass");
      if (s->level >= 0 && s->line_nodes == 1 && !s->sampled && (s->sd || s->seen) &&
          s->cold != us->level_footprint[s->level])
        st = cs_fail(diag, CS_E_TRACE, "unit %" PRIu32 " depth %d: %" PRIu64 " distinct nodes "
                     "decoded but the footer says %" PRIu64, u, s->level, s->cold,
                     us->level_footprint[s->level]);
    }
    if (st) break;
    assert(unit_invariants(&R));
    for (size_t i = 0; i < R.nstreams; i++) hist_to_tails(&R.streams[i]);
    unit_rows(&R, u);
    for (size_t i = 0; i < n * R.levels && !st; i++) {
      const cs_result *row = &R.unit_rows[i];
      if (configs[i / R.levels].unified && i % R.levels != 0 && i % R.levels != R.depth)
        continue;
      st = push_row(run, row);
      add_row(&all[i], row);
      all[i].level = row->level;
      all[i].cache_bytes = row->cache_bytes;
    }
  }
  for (size_t i = 0; i < n * R.levels && !st; i++) {                  /* 4 */
    if (configs[i / R.levels].unified && i % R.levels != 0 && i % R.levels != R.depth)
      continue;
    all[i].cache_bytes *= R.h->units;
    st = push_row(run, &all[i]);
  }
  /* The shared L2s, then the order of the rows. */
  for (size_t ci = 0; ci < n && !st; ci++) {
    if (!configs[ci].has_l2) continue;
    cs_result *l2rows = calloc((size_t)R.h->units + 1, sizeof *l2rows);
    st = l2rows ? l2_pass(&R, ci, l2rows, diag) : CS_E_NOMEM;
    if (!st) st = l2_merge(run, ci, l2rows, R.h->units);
    if (!st) st = push_explain(run, ci, CS_LEVEL_L2, CS_HOW_SIMULATED, "l2: shared by %u "
                               "units, fed with their misses round-robin by ray, replayed "
                               "read by read", R.h->units);
    free(l2rows);
  }
  if (!st) qsort(run->rows, run->nrows, sizeof *run->rows, row_cmp);
  pool_stop(&R);
  fmt_decoder_free(own);
  free(all);
  runner_free(&R);
  if (st) {
    if (diag && diag->status != st) cs_fail(diag, st, "%s", cs_strerror(st));
    cs_run_free(run);
    return st;
  }
  *out = run;
  return CS_OK;
}

void cs_run_free(cs_run *run) {
  if (!run) return;
  free(run->rows);
  free(run->explain);
  free(run);
}

size_t cs_run_result_count(const cs_run *run) { return run->nrows; }
const cs_result *cs_run_result(const cs_run *run, size_t i) {
  return i < run->nrows ? &run->rows[i] : NULL;
}
size_t cs_run_explain_count(const cs_run *run) { return run->nexplain; }
const cs_explain *cs_run_explain(const cs_run *run, size_t i) {
  return i < run->nexplain ? &run->explain[i] : NULL;
}
