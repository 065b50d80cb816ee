/*
** cs_internal.h: what the files of cachesim share and callers do not see.
**
**   0. The batch runner's block sizes (run.c), which the tests read too.
**   1. cs_diag helpers (cs_fail).
**   2. cs_map, an open-addressing hash map from 64-bit keys to 64-bit values,
**      used wherever a line address must be found fast: first-reference
**      sets, next-use tables, the lookup of very associative caches.
**   3. cs_sd, the stack-distance engine (one fully associative LRU stack at
**      every capacity at once), and cs_aa, the all-associativity engine
**      (set-associative LRU at every power-of-two set count at once).
**   4. The cache engine shared by the replacement policies (cs_cache) and
**      the policy ops table (cs_policy_ops).  The engine itself lives in
**      policy/engine.inc, a template each policy file includes.
**
** Line addresses: a node code c in a level with line_nodes 1 has line c; with
** line_nodes 8 its line is c >> 3 (the root, alone at depth 0, has line 0).
** CS_NO_LINE, all ones, marks an empty way.
*/
#ifndef OCTRACE_CS_INTERNAL_H
#define OCTRACE_CS_INTERNAL_H

#include "cs.h"

#include <stdarg.h>
#include <stdint.h>

/* ---- 0. the runner's block size ---- */

/* Reads the batch runner (run.c) splits into its streams at a time, then
** simulates; here so that tests can see them.
** Default 65536: a block's streams (8 bytes a read) stay in the L2 cache
** while every config replays them; smaller blocks cost more thread
** meetings, larger ones more cache misses.  But each replayed cache's
** state is read back from memory once a block, and when the caches of a
** run take more than CS_BLOCK_STATE bytes together that costs more than
** the streams do: such a run takes bigger blocks, up to CS_BLOCK_BIG reads
** and as long as its streams take no more memory than its caches (run.c,
** pick_block).  Defaults
** 16 MiB and 2^20: on the bunny benchmark trace, 768 configs of LRU and
** SRRIP (113 MB resident) ran in 1.84 s instead of 2.48 (4 Mi reads: 1.82
** s, with 45 MB more of streams) and 3072 configs of 8 policies in 10.5
** instead of 14.8; 64 LRU configs, whose pass keeps no cache state, are
** 15% slower with big blocks and keep small ones; 64 LRU and SRRIP
** configs (about 20 MB) were the same either way. */
#define CS_BLOCK 65536u
#define CS_BLOCK_BIG (1u << 20)
#define CS_BLOCK_STATE (16ull << 20)

/* ---- 1. diagnostics ---- */

/* Fill diag (if not NULL) with st and a printf-formatted message; returns
** st.  Messages are one line. */
cs_status cs_fail(cs_diag *diag, cs_status st, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* ---- 2. cs_map ---- */

#define CS_NO_LINE UINT64_MAX

typedef struct cs_map cs_map;
/* A map sized for about `expect` keys (it grows when needed).  Keys may be
** any value but CS_NO_LINE. */
cs_map *cs_map_create(uint64_t expect);
void cs_map_free(cs_map *m);
void cs_map_clear(cs_map *m);
uint64_t cs_map_size(const cs_map *m);
/* The slot of key's value, inserted with value `init` if absent; *fresh is
** set to 1 when it was inserted (fresh may be NULL).  NULL if out of
** memory.  The pointer is valid until the next insertion. */
uint64_t *cs_map_upsert(cs_map *m, uint64_t key, uint64_t init, int *fresh);
/* The value's slot, or NULL if absent. */
uint64_t *cs_map_find(const cs_map *m, uint64_t key);
/* Remove key if present; returns 1 if it was. */
int cs_map_erase(cs_map *m, uint64_t key);
/* Walk the entries in no fixed order: start with *pos = 0; each call
** returns the next entry's value slot (its key in *key, if key is not
** NULL), then NULL at the end.  Values may be written during a walk; keys
** may not be inserted or erased. */
uint64_t *cs_map_next(const cs_map *m, uint64_t *pos, uint64_t *key);
/* Start loading the slot where key's probe begins (a hint; no effect on
** the content), for callers that know their keys ahead. */
void cs_map_prefetch(const cs_map *m, uint64_t key);
/* A zeroed array of `bytes` (huge pages when large: map.c, part 4), NULL
** if out of memory; cs_big_free must be given the same size. */
void *cs_big_calloc(size_t bytes);
void cs_big_free(void *p, size_t bytes);

/* ---- 3. one-pass curve engines ---- */

#define CS_SD_COLD UINT64_MAX     /* stack distance of a first reference */

typedef struct cs_sd cs_sd;
/* A stack-distance engine; footprint_hint is the expected number of
** distinct lines (memory is 26 to 52 bytes per distinct line, whatever the
** number of accesses: the line -> last access map, plus 0.75 to 1.5 bytes
** of counting tree).  NULL out of memory. */
cs_sd *cs_sd_create(uint64_t footprint_hint);
void cs_sd_free(cs_sd *s);
/* Access line (any value but CS_NO_LINE); returns the number of distinct
** other lines accessed since its previous access, or CS_SD_COLD.  A fully
** associative LRU cache of C lines hits exactly when the result is < C. */
uint64_t cs_sd_access(cs_sd *s, uint64_t line);
/* cs_sd_access on lines[0..n) in order, dist[i] the result of lines[i];
** faster on large footprints (it prefetches the map ahead). */
void cs_sd_access_n(cs_sd *s, const uint64_t *lines, size_t n, uint64_t *dist);
/* 1 once an allocation of cs_sd_access failed (the engine grows with the
** footprint); every result from that access on is meaningless. */
int cs_sd_failed(const cs_sd *s);

typedef struct cs_aa cs_aa;
/* Largest all-associativity engine, in tags: (2^(max_log2_sets+1) - 1) *
** max_ways must not exceed it.  Default 2^26 tags (512 MiB of address
** space, touched only where lines fall), which admits max_log2_sets 21 at
** 16 ways or 20 at 32. */
#define CS_AA_MAX_TAGS (1ull << 26)
/* Set counts whose sets have at most this many ways keep each set as a
** plain array, most recent first, instead of a ring: a move to the front
** shifts the entries before it (a miss shifts them all), but no ring head
** is read, which at the fine set counts, whose sets are spread over
** megabytes, saves a cache miss per access.  Default 8 (a miss shifts at
** most 7 entries); above, rings, whose misses cost no shift.  On the
** 64-config benchmark batch 8 was a few percent faster than 16, and 32 or
** 64 slower still. */
#define CS_AA_LINEAR_WAYS 8
/* All-associativity LRU for sets 2^0 .. 2^max_log2_sets (index: low bits of
** the line) and ways 1..max_ways, over lines up to max_line (UINT64_MAX if
** unknown; below 2^32 - 1 the stacks take 4 bytes an entry instead of 8).
** NULL when max_ways is 0, beyond CS_AA_MAX_TAGS, or out of memory. */
cs_aa *cs_aa_create(unsigned max_log2_sets, unsigned max_ways, uint64_t max_line);
/* The same with its own number of ways for each set count 2^s, s <
** nlev; a set count with 0 ways is not simulated (its misses read 0).
** The tags, sum of 2^s * ways[s], must not exceed CS_AA_MAX_TAGS. */
cs_aa *cs_aa_create_levels(unsigned nlev, const unsigned *ways, uint64_t max_line);
void cs_aa_free(cs_aa *a);
/* The filter of cs_aa_expect: CS_AA_FILTER_BITS bits per expected line,
** rounded up to a power of two, at most CS_AA_FILTER_MAX bits.  Defaults
** 16 and 2^27 (16 MiB): about 6% of first accesses collide with an earlier
** line's bit and take the search, which finds nothing; fewer bits save
** memory (touched at random, so it all costs) and lose more first accesses
** to the search. */
#define CS_AA_FILTER_BITS 16
#define CS_AA_FILTER_MAX (1ull << 27)
/* Say that about `lines` distinct lines will be accessed: a filter of the
** lines seen then tells most first accesses apart, and those skip the
** search.  Only before the first access; returns 0 (and nothing changes)
** when called twice or out of memory. */
int cs_aa_expect(cs_aa *a, uint64_t lines);
/* Access line (any value but CS_NO_LINE). */
void cs_aa_access(cs_aa *a, uint64_t line);
/* Access lines[0..n) in order.  dist, when not NULL, holds the lines'
** stack distances from cs_sd (CS_SD_COLD: a first access), which then
** tell first accesses apart instead of the filter. */
void cs_aa_access_n(cs_aa *a, const uint64_t *lines, const uint64_t *dist, size_t n);
/* misses[s * max_ways + (w - 1)] so far, for w up to the ways of set
** count 2^s (max_ways: the most of any set count). */
const uint64_t *cs_aa_misses(const cs_aa *a);

/* ---- 4. the cache engine and the policy ops table ---- */

/* One simulated cache.  Ways of set s are slots s*ways .. s*ways+ways-1.
** The policy's state is three byte arrays it sizes through its ops table. */
typedef struct cs_cache {
  const cs_policy_ops *ops;      /* the policy */
  uint64_t sets, ways;           /* geometry; ways >= 1 */
  unsigned set_shift;            /* log2(sets) when a power of two, else 0 */
  int set_pow2;                  /* sets is a power of two */
  int index;                     /* cs_index */
  uint64_t *tag;                 /* [sets * ways] line address or CS_NO_LINE */
  uint8_t *line_state;           /* [sets * ways * ops->line_state] */
  uint8_t *set_state;            /* [sets * set_bytes] */
  size_t set_bytes;              /* set_state bytes a set: ops->set_state,
                                    times ways for CS_POL_SET_PER_WAY */
  uint8_t *cache_state;          /* [ops->cache_state] */
  cs_map *where;                 /* line -> slot, when ways > CS_LINEAR_WAYS */
  uint64_t *fill;                /* [sets] valid ways of each set */
  uint32_t *last;                /* [sets] the way last hit or filled */
  void *block;                   /* tag, fill, last and the three state
                                    arrays, in one block (cache.c) */
  size_t block_bytes;            /* its size (cs_cache_block_bytes) */
  int owns_block;                /* 1: cs_cache_free frees it; 0: a slice of
                                    the caller's arena */
  uint64_t rng;                  /* state of the seeded generator */
  uint64_t seed;                 /* its seed, where cs_cache_reset puts it */
  uint64_t clock;                /* accesses so far (policies may use it) */
  uint64_t hits, misses;         /* counters */
} cs_cache;

/* Sets with more ways than this find a line through the `where` map instead
** of a linear scan of the tags.  Default 32: a scan of 32 tags costs about
** what one hash probe does. */
#define CS_LINEAR_WAYS 32

/* Policy flags. */
#define CS_POL_FILLS_FIRST 1u     /* never evicts while its set has an empty way
                                    (so a cache that holds the whole footprint
                                    misses exactly once per line) */
#define CS_POL_NEXT_USE 2u        /* needs the next-use time of every access */
#define CS_POL_LRU_STACK 4u       /* behaves exactly as LRU (curves apply) */
#define CS_POL_SET_PER_WAY 8u     /* set_state is per way: ways * set_state bytes */
#define CS_POL_POW2_WAYS 16u      /* needs a power-of-two number of ways */
#define CS_POL_LRU_AT_2 32u       /* at two ways it is exactly LRU (the
                                    runner then treats it as LRU: run.c,
                                    lru_equivalent) */

struct cs_policy_ops {
  const char *name;              /* lower case, as written in configs */
  const char *summary;           /* one line */
  unsigned flags;                /* CS_POL_* */
  size_t line_state;             /* bytes of state per way */
  size_t set_state;              /* bytes of state per set */
  size_t cache_state;            /* bytes of state per cache */
  /* Put the policy state of an empty cache in place (the arrays are zeroed
  ** before); NULL when all-zero state is right. */
  void (*reset)(cs_cache *c);
  /* Replay lines[0..n) (line addresses); next[i], when the policy asks for
  ** it, is the index in the level's whole stream of the next access to the
  ** same line, or UINT64_MAX.  `base` is the stream index of lines[0].
  ** Adds to c->hits and c->misses. */
  void (*run)(cs_cache *c, const uint64_t *lines, const uint64_t *next,
              uint64_t base, size_t n);
  /* One access of `line`, counted like run's; returns 1 on a hit.  Not for
  ** CS_POL_NEXT_USE policies (it has no next use to give). */
  int (*access)(cs_cache *c, uint64_t line);
};

/* A level's policy: its own, or the registry's first (LRU) when the config
** left it unset. */
static inline const cs_policy_ops *cs_level_policy(const cs_level_cfg *l) {
  return l->policy ? l->policy : cs_policy_at(0);
}

/* Create a cache of the level's geometry and policy (ops from l, or LRU). */
cs_status cs_cache_check(const cs_level_cfg *l);
cs_status cs_cache_create(const cs_level_cfg *l, cs_cache **out);
/* The same with its arrays in block, cs_cache_block_bytes(l) bytes (64-byte
** aligned) that the caller owns and frees after the cache; NULL: the
** cache allocates its own, as cs_cache_create. */
cs_status cs_cache_create_in(const cs_level_cfg *l, void *block, cs_cache **out);
size_t cs_cache_block_bytes(const cs_level_cfg *l);
/* The bytes of state a cache of l (cs_cache_check passed) takes: its tags,
** fill counts, last ways, the policy's arrays and, past CS_LINEAR_WAYS
** ways, about what its map takes.  The runner sizes its blocks by it. */
uint64_t cs_cache_state_bytes(const cs_level_cfg *l);
void cs_cache_free(cs_cache *c);
/* Back to the state cs_cache_create gives, in the same memory: every way
** empty, counters 0, the generator at its seed. */
void cs_cache_reset(cs_cache *c);

/* The set of a line. */
static inline uint64_t cs_cache_set(const cs_cache *c, uint64_t line) {
  uint64_t h = line;
  if (c->index == CS_INDEX_XOR && c->set_shift) {
    /* Fold the line in k-bit pieces: up to four of them (shifts of 64 or
    ** more, which C leaves undefined, count as 0). */
    unsigned k = c->set_shift;
    if (k < 64) h ^= line >> k;
    if (2 * k < 64) h ^= line >> (2 * k);
    if (3 * k < 64) h ^= line >> (3 * k);
  } else if (c->index == CS_INDEX_XOR) {
    h = line ^ (line >> 17) ^ (line >> 31);
  }
  return c->set_pow2 ? h & (c->sets - 1) : h % c->sets;
}

/* The line address of node code `code` for lines of line_nodes nodes. */
static inline uint64_t cs_line_of(uint64_t code, uint32_t line_nodes) {
  return line_nodes == 8 ? code >> 3 : code;
}

/* The largest line of any node of depth d (< 21): depth d's codes are
** [8^d, 2 * 8^d) (formats/morton.md). */
static inline uint64_t cs_max_line(unsigned d, uint32_t line_nodes) {
  return cs_line_of((2ull << (3 * d)) - 1, line_nodes);
}

/* splitmix64 step: the seeded generator of randomized policies and SHARDS. */
static inline uint64_t cs_mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
static inline uint64_t cs_rand(uint64_t *state) {
  return cs_mix64(*state += 0x9e3779b97f4a7c15ull);
}

/* Population count.  Without a popcnt instruction in the target (the
** default x86-64 baseline has none) __builtin_popcountll is a library
** call; the inline bit-slicing version is several times faster then. */
static inline unsigned cs_popcount64(uint64_t x) {
#if defined(__POPCNT__) || !defined(__x86_64__)
  return (unsigned)__builtin_popcountll(x);
#else
  x = x - ((x >> 1) & 0x5555555555555555ull);
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0full;
  return (unsigned)((x * 0x0101010101010101ull) >> 56);
#endif
}

#endif /* OCTRACE_CS_INTERNAL_H */
