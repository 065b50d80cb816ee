/*
** cs.h: the public interface of octrace's cache simulator (prefix cs_).
**
** cachesim replays node-access traces (formats/fmt.h) against the caches of
** an SVO ray caster: every execution unit has one private cache per octree
** depth, and an optional shared second level sits behind the units.  This
** header is the module's only public face.  It has five parts:
**
**   1. Status codes.  Every fallible call returns a cs_status, named by
**      cs_strerror(); calls that parse text or read files also fill a
**      cs_diag with one line naming the file, the place and the problem.
**   2. Design points.  cs_level_cfg is the cache of one depth; cs_config is
**      one named design point (a cache per depth, or one unified cache, and
**      an optional shared L2).  Configs come from YAML/JSON files, from the
**      compact `--level` syntax, or from presets (cachesim/config.md).
**   3. Policies.  Replacement policies are static ops tables, one file each,
**      listed in one registry (cachesim/policy/registry.c).  Callers find
**      them by name.
**   4. Runs.  cs_run() simulates many configs over one decode pass of a
**      trace and fills one cs_result per (config, unit, level).
**   5. Curves.  Exact one-pass miss curves per level: fully associative LRU
**      at every capacity, and set-associative LRU at every power-of-two set
**      count and way count up to a bound.
**
** Nothing in this module prints or exits.  Opaque handles come in
** create/free pairs and every free accepts NULL.
*/
#ifndef OCTRACE_CS_H
#define OCTRACE_CS_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "fmt.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------ */
/* 1. Status codes                                                          */
/* ------------------------------------------------------------------------ */

typedef enum cs_status {
  CS_OK = 0,
  CS_E_NOMEM,        /* out of memory */
  CS_E_ARG,          /* the caller passed an invalid argument */
  CS_E_IO,           /* a file could not be read or written */
  CS_E_SYNTAX,       /* a config file or option is not well formed */
  CS_E_KEY,          /* an unknown or repeated key */
  CS_E_VALUE,        /* a value out of range or of the wrong kind */
  CS_E_GEOMETRY,     /* impossible cache geometry (lines, ways, sets) */
  CS_E_POLICY,       /* an unknown replacement policy */
  CS_E_LEVEL,        /* a depth of the trace has no cache and no default */
  CS_E_TRACE,        /* the trace is unreadable or corrupt (see fmt) */
  CS_E_LIMIT         /* beyond a limit of this build (documented there) */
} cs_status;

const char *cs_strerror(cs_status s);

/* Where and why a call failed, as one line for main() to print:
** "FILE:LINE: message" or "message".  Filled only on failure. */
typedef struct cs_diag {
  cs_status status;              /* same value as returned */
  char msg[320];                 /* one line, no trailing newline */
} cs_diag;

/* ------------------------------------------------------------------------ */
/* 2. Design points                                                         */
/* ------------------------------------------------------------------------ */

#define CS_MAX_LEVELS FMT_MORTON_MAX_DEPTH /* depths 0..20 hold internal nodes */
#define CS_NAME_MAX 63                     /* longest config name */
#define CS_MAX_LINES (1ull << 32)          /* largest cache of one level */

typedef enum cs_kind {
  CS_KIND_UNSET = 0,             /* no entry: an error if the trace reads it */
  CS_KIND_CACHE,                 /* a real cache */
  CS_KIND_BYPASS,                /* no cache: every read goes to the OsM */
  CS_KIND_INFINITE               /* the ideal cache: only first reads miss */
} cs_kind;

typedef enum cs_index {
  CS_INDEX_LOW = 0,              /* set = line address mod sets (sets: 2^k) */
  CS_INDEX_XOR = 1               /* set = XOR-fold of the line address, mod sets */
} cs_index;

typedef struct cs_policy_ops cs_policy_ops;

/* The cache of one depth (or the unified cache, or the L2). */
typedef struct cs_level_cfg {
  int kind;                      /* cs_kind */
  uint64_t lines;                /* lines = sets * ways, >= 1 */
  uint64_t ways;                 /* 1..lines; 0 means full (ways = lines) */
  const cs_policy_ops *policy;   /* replacement policy; NULL means LRU */
  uint32_t line_nodes;           /* 1, or 8: a line holds the siblings p<<3|0..7 */
  int index;                     /* cs_index */
  uint32_t tag_bits;             /* size account: tag bits per line (default 32) */
  uint32_t data_bits;            /* size account: data bits per line (default
                                    16 * line_nodes, a 16-bit descriptor each) */
  uint64_t seed;                 /* seed of randomized policies (default 1) */
} cs_level_cfg;

/* Fill l with the defaults of a real cache: 1 line, full, LRU, 1 node per
** line, low index, 32 tag bits, 16 data bits, seed 1. */
void cs_level_default(cs_level_cfg *l);

/* Check one level's geometry: lines >= 1, ways divides lines, sets a power
** of two when index is low, line_nodes 1 or 8. */
cs_status cs_level_check(const cs_level_cfg *l, cs_diag *diag);

/* Sets of a level (lines / ways, with ways 0 read as lines). */
uint64_t cs_level_sets(const cs_level_cfg *l);

/* One design point. */
typedef struct cs_config {
  char name[CS_NAME_MAX + 1];    /* shown in the output's config column */
  cs_level_cfg level[CS_MAX_LEVELS]; /* the cache of each depth */
  cs_level_cfg deflt;            /* used for depths left CS_KIND_UNSET, when
                                    its kind is not CS_KIND_UNSET */
  int unified;                   /* 1: one cache (field `unified`) for all depths */
  cs_level_cfg unified_cfg;      /* the unified cache, when unified */
  int has_l2;                    /* 1: a shared second level behind the units */
  cs_level_cfg l2;               /* the L2 (one cache for all depths) */
} cs_config;

/* An empty config named `name`: every level unset, no default, no L2. */
void cs_config_init(cs_config *c, const char *name);

/* The effective cache of depth d: level[d], or the default if unset. */
const cs_level_cfg *cs_config_level(const cs_config *c, unsigned d);

/* Check every level of c that a trace of `depth` reads (0..depth-1): each
** must be set (or covered by the default) and have a valid geometry. */
cs_status cs_config_check(const cs_config *c, unsigned depth, cs_diag *diag);

/* Bytes of cache of c for a trace of `depth`: sum over its levels of
** lines * (tag_bits + data_bits) / 8 (bypass and infinite count 0), plus the
** L2.  Per unit. */
double cs_config_bytes(const cs_config *c, unsigned depth);

/* Presets (cachesim/config.md):
**   naive      every depth bypassed: OsM reads are all reads;
**   thesis:L   depth 0 one line (the root register), depths 1, 2 and 3 with
**              8, 64 and 512 lines, deeper depths L lines; full LRU.
** Fills c; the name is the preset's text. */
cs_status cs_preset(const char *text, cs_config *c, cs_diag *diag);

/* Apply one compact level spec to c, as in `--level 4-9:lines=4096,ways=8,
** policy=srrip`.  The part before ':' is a depth, a range D-E, `default`,
** `unified` or `l2`; the part after is key=value pairs, or one of the words
** `bypass` and `infinite`.  Keys are those of the config file. */
cs_status cs_level_apply(cs_config *c, const char *spec, cs_diag *diag);

/* Read a config file (YAML 1.1, of which JSON is a subset) holding one or
** more named configs (format in cachesim/config.md).  On success *out is a
** malloc'd array of *n configs that the caller frees with free(). */
cs_status cs_config_load(const char *path, cs_config **out, size_t *n, cs_diag *diag);
/* The same on text in memory; `name` is used in messages in place of a path. */
cs_status cs_config_parse(const char *text, size_t len, const char *name,
                          cs_config **out, size_t *n, cs_diag *diag);

/* ------------------------------------------------------------------------ */
/* 3. Policies                                                              */
/* ------------------------------------------------------------------------ */

/* The policy named `name` (case-insensitive), or NULL. */
const cs_policy_ops *cs_policy_find(const char *name);
/* The i-th registered policy, or NULL past the end. */
const cs_policy_ops *cs_policy_at(size_t i);
const char *cs_policy_name(const cs_policy_ops *p);
/* One line on what the policy does. */
const char *cs_policy_summary(const cs_policy_ops *p);
/* The registered policy names, comma separated ("lru, fifo, ..."), into
** buf of cap bytes, cut short when they do not fit; for messages that list
** the known policies. */
void cs_policy_names(char *buf, size_t cap);

/* ------------------------------------------------------------------------ */
/* 4. Runs                                                                  */
/* ------------------------------------------------------------------------ */

#define CS_LEVEL_TOTAL (-1)      /* cs_result.level of a per-unit total row */
#define CS_LEVEL_L2 (-2)         /* cs_result.level of a shared-L2 row */
#define CS_LEVEL_UNIFIED (-3)    /* cs_result.level of a unified cache's row */
#define CS_UNIT_ALL (-1)         /* cs_result.unit of a row summed over units */

typedef enum cs_how {            /* how a level's numbers were obtained */
  CS_HOW_SIMULATED = 0,          /* replayed access by access */
  CS_HOW_BYPASS,                 /* no cache: misses = accesses */
  CS_HOW_INFINITE,               /* ideal cache: misses = footprint */
  CS_HOW_FITS,                   /* capacity >= footprint under a policy that
                                    fills invalid ways first: misses = footprint */
  CS_HOW_CURVE,                  /* read off the exact LRU curve */
  CS_HOW_SAMPLED,                /* estimated from a spatial sample */
  CS_HOW_EMPTY                   /* the level has no accesses */
} cs_how;

const char *cs_how_name(cs_how h);

/* One row of output: a (config, unit, level) triple of one trace. */
typedef struct cs_result {
  size_t config;                 /* index into the run's configs */
  int unit;                      /* 0..K-1, or CS_UNIT_ALL */
  int level;                     /* depth, or CS_LEVEL_TOTAL, _L2, _UNIFIED */
  uint64_t accesses;             /* node reads presented to this cache */
  uint64_t hits, misses;         /* hits + misses == accesses */
  uint64_t compulsory;           /* first references (distinct lines) */
  int64_t capacity;              /* misses of a fully associative LRU of the
                                    same lines, minus compulsory */
  int64_t conflict;              /* misses - compulsory - capacity; may be
                                    negative (Hill's definition) */
  int three_c;                   /* 1 if the 3C fields are known */
  uint64_t osm_reads;            /* reads that reach the OsM from this row */
  uint64_t naive_reads;          /* reads the naive system would make */
  double cache_bytes;            /* size account of this row's caches */
  double osm_bytes;              /* osm_reads * 2 bytes per descriptor
                                    (16 * line_nodes bits per line read) */
  int how;                       /* cs_how; totals: the least exact part */
  double error;                  /* sampled rows: estimated absolute error of
                                    the hit rate (1 sigma); else 0 */
} cs_result;

/* Run options; cs_run_opts_default() gives the defaults. */
typedef struct cs_run_opts {
  unsigned threads;              /* worker threads, 0 = one per core; default 0 */
  int three_c;                   /* 1 (default): compute the 3C split; it costs
                                    one stack-distance pass per simulated
                                    level, shared by every config */
  int analytic;                  /* 1 (default): decide levels analytically when
                                    the outcome is known; 0 simulates every
                                    level (used by tests and benchmarks) */
  double sample;                 /* SHARDS rate in (0, 1]; 1 (default) = exact */
  uint64_t sample_exact_below;   /* levels whose footprint is below this stay
                                    exact when sampling; default 65536 */
  uint64_t sample_seed;          /* hash seed of the sample; default 0 */
  fmt_decoder *decoder;          /* NULL (default): the run makes its own.
                                    A caller that runs many traces may pass
                                    one to reuse: a fresh decoder's first
                                    chunk costs page faults on its 8 bytes a
                                    read of buffers (a third of a one-config
                                    run on a 16 M-read trace).  Not used
                                    by two runs at once. */
  uint32_t block;                /* reads split and replayed at a time: 0
                                    (default) picks 65536, or up to 2^20
                                    when the replayed caches take more than
                                    16 MiB together (CS_BLOCK, cs_internal.h);
                                    else 1..2^22 (tests, benchmarks).  The
                                    results are the same for any block */
} cs_run_opts;

void cs_run_opts_default(cs_run_opts *o);

/* Why each level of each config was or was not simulated (--explain). */
typedef struct cs_explain {
  size_t config;
  int level;
  int how;                       /* cs_how */
  char why[160];                 /* one line */
} cs_explain;

typedef struct cs_run cs_run;

/* Simulate configs[0..n) over the trace r.  Every config is checked first
** (cs_config_check).  The trace is streamed once, whatever n is. */
cs_status cs_run_trace(fmt_trace_reader *r, const cs_config *configs, size_t n,
                       const cs_run_opts *opts, cs_run **out, cs_diag *diag);
void cs_run_free(cs_run *run);

/* The rows: for each config, per unit then CS_UNIT_ALL, the levels in depth
** order (or the one CS_LEVEL_UNIFIED row of a unified config), then the
** L2 row (if any), then the total row. */
size_t cs_run_result_count(const cs_run *run);
const cs_result *cs_run_result(const cs_run *run, size_t i);
size_t cs_run_explain_count(const cs_run *run);
const cs_explain *cs_run_explain(const cs_run *run, size_t i);

/* The long-form CSV (output.c): the header of the result columns
** (config,unit,level,accesses,...,how,hit_rate_err), one row of them for r
** (config is the config's name; ends with a newline), one field quoted as
** CSV needs, and the name of a level ("3", "total", "l2", "unified"). */
const char *cs_csv_columns(void);
void cs_csv_row(FILE *f, const cs_result *r, const char *config);
void cs_csv_field(FILE *f, const char *s);
const char *cs_level_name(int level, char *buf, size_t n);

/* ------------------------------------------------------------------------ */
/* 5. Curves                                                                */
/* ------------------------------------------------------------------------ */

/* The exact fully associative LRU miss curve of one (unit, level):
** misses(C) for every capacity C >= 1 lines.  dist[k] counts the reuses at
** stack distance k (k distinct other lines since the last use), cold the
** first references; misses(C) = cold + sum of dist[k] for k >= C. */
typedef struct cs_fa_curve {
  int unit, level;
  uint32_t line_nodes;
  uint64_t accesses;
  uint64_t cold;                 /* first references */
  uint64_t max_dist;             /* dist has max_dist + 1 entries: the
                                    largest distance seen (0 if none) */
  uint64_t *dist;
  const uint64_t *tail;          /* NULL, or max_dist + 2 entries: tail[k] =
                                    sum of dist[j] for j >= k, so that
                                    cs_fa_misses is O(1) (curves made by
                                    cs_curves_trace always have it) */
} cs_fa_curve;

/* All-associativity LRU: misses for sets = 2^s (s = 0..max_log2_sets) and
** ways = 1..max_ways, index low. */
typedef struct cs_aa_curve {
  int unit, level;
  uint32_t line_nodes;
  uint64_t accesses;
  unsigned max_log2_sets, max_ways;
  uint64_t *misses;              /* [s * max_ways + (w - 1)] */
} cs_aa_curve;

typedef struct cs_curves cs_curves;

/* Compute the curves of every (unit, level) of r for lines of line_nodes
** nodes (1 or 8), in one decode pass.  max_ways 0 skips the
** all-associativity part; otherwise (2^(max_log2_sets+1) - 1) * max_ways
** must not exceed 2^26 (CS_E_LIMIT), which admits 2^21 sets at 16 ways.
** The curves hold one entry per (unit, level) with accesses, units in
** order, then levels in depth order.  Units run on `threads` threads (0:
** one per core).  A chunk that fails to decode gives CS_E_TRACE. */
cs_status cs_curves_trace(fmt_trace_reader *r, uint32_t line_nodes,
                          unsigned max_log2_sets, unsigned max_ways,
                          unsigned threads, cs_curves **out, cs_diag *diag);
void cs_curves_free(cs_curves *c);
size_t cs_curves_count(const cs_curves *c);
const cs_fa_curve *cs_curves_fa(const cs_curves *c, size_t i);
const cs_aa_curve *cs_curves_aa(const cs_curves *c, size_t i); /* NULL if skipped */
/* misses(C) of a fully associative LRU with C lines (C = 0: every access).
** O(1) with f->tail, else O(max_dist). */
uint64_t cs_fa_misses(const cs_fa_curve *f, uint64_t capacity);

#ifdef __cplusplus
}
#endif
#endif /* OCTRACE_CS_H */
