/*
** packed.inc: the replay of a policy whose state for a set of at most
** CS_PACKED_WAYS ways fits in 16 bits, written once for the policies that
** have such a form (the RRIP family, NRU, bit pseudo-LRU; tree pseudo-LRU
** was measured no faster packed, its walks being the same dependent steps,
** and stays on the engine).
**
** A policy file defines the engine's three hooks (engine.inc) for sets of
** any size, and three more on the packed word of a small set:
**
**   pk_hit(c, set, w, way, W)    line `way` was hit;
**   pk_victim(c, set, w, W)      the way to evict from a full set;
**   pk_fill(c, set, w, way, W)   the missing line was just put in `way`;
**
** where *w is the set's 32-bit word (the first 4 bytes of its set_state,
** so the policy's ops must give a set at least 4 bytes; the policy owns
** bits 0-15, this file bits 16-23) and W the way count, a constant in
** each instance.  Then it includes this file, which defines pol_run and
** pol_access: sets of at most CS_PACKED_WAYS ways go through the packed
** loop, larger ones through the engine.  Both follow the engine's steps, in
** the same order, so a policy gives the same misses (and draws the same
** random numbers) either way; the tests run every geometry of both kinds
** against the reference.
**
** The word: bits 0-15 the policy's; bits 16-19 the way hit or filled last;
** bits 20-23 the count of filled ways (0..8).  An all-zero word is an
** empty set, so calloc'd set_state needs no reset.
*/
#ifndef OCTRACE_POLICY_HOOKS
#error "define the engine's hooks and OCTRACE_POLICY_HOOKS before including packed.inc"
#endif

#include <assert.h>

#define pol_run engine_run
#define pol_access engine_access
#include "engine.inc"
#undef pol_run
#undef pol_access

/* Largest way count of the packed form.  Default 8: the last way and the
** fill count take 4 bits each, and 8 ways of 2-bit RRPVs fill the
** policy's 16.  On the benchmark trace the packed form took about a third
** off the replay of 8-way SRRIP, NRU and bit-PLRU sets
** (results/bench/README.md). */
#define CS_PACKED_WAYS 8

static inline uint32_t *pk_word(cs_cache *c, uint64_t set) {
  assert(c->set_bytes >= sizeof(uint32_t));
  return (uint32_t *)(void *)(c->set_state + set * c->set_bytes);
}

/* One access to a packed set of W ways; returns 1 on a hit.  The engine's
** steps (engine.inc), on the word:
**   1. the way hit or filled last holds the line: a hit;
**   2. else compare the line with the W tags (straight-line code): a hit,
**      and the way becomes the last way;
**   3. a miss: the next empty way while the set is filling, else the
**      policy's victim; the line goes in and its way becomes the last. */
static inline __attribute__((always_inline)) int pk_one(cs_cache *c, uint64_t line,
                                                        const unsigned W) {
  const uint64_t set = cs_cache_set(c, line);
  uint64_t *t = c->tag + set * W;
  uint32_t *wp = pk_word(c, set), w = *wp;
  const unsigned last = (w >> 16) & 15;
  if (t[last] == line) {                                     /* 1 */
    pk_hit(c, set, &w, last, W);
    *wp = w;
    return 1;
  }
  unsigned m = 0;                                            /* 2 */
#pragma GCC unroll 8
  for (unsigned i = 0; i < W; i++) m |= (unsigned)(t[i] == line) << i;
  unsigned way;
  if (m) {
    way = (unsigned)__builtin_ctz(m);
    pk_hit(c, set, &w, way, W);
    *wp = (w & ~(15u << 16)) | way << 16;
    return 1;
  }
  const unsigned fill = (w >> 20) & 15;                      /* 3 */
  if (fill < W) {
    way = fill;
    w += 1u << 20;
  } else {
    way = pk_victim(c, set, &w, W);
  }
  assert(way < W);
  t[way] = line;
  pk_fill(c, set, &w, way, W);
  *wp = (w & ~(15u << 16)) | way << 16;
  return 0;
}

static inline __attribute__((always_inline)) uint64_t pk_run_n(cs_cache *c,
                                                               const uint64_t *lines,
                                                               size_t n, const unsigned W) {
  uint64_t hits = 0;
  for (size_t k = 0; k < n; k++) hits += (uint64_t)pk_one(c, lines[k], W);
  return hits;
}

/* Whether a cache takes the packed form.  PK_ENABLED, when a policy file
** defines it before including this file, can turn the form off for some
** settings of its own knobs (rrip.h: RRPVs of other than 2 bits). */
#ifndef PK_ENABLED
#define PK_ENABLED 1
#endif
static inline int pk_packed(const cs_cache *c) {
  return PK_ENABLED && c->ways <= CS_PACKED_WAYS;
}

/* Replay: the packed instance for the way count, or the engine. */
static void pol_run(cs_cache *c, const uint64_t *lines, const uint64_t *next, uint64_t base,
                    size_t n) {
  uint64_t hits;
  switch (pk_packed(c) ? c->ways : 0) {
  case 1: hits = pk_run_n(c, lines, n, 1); break;
  case 2: hits = pk_run_n(c, lines, n, 2); break;
  case 3: hits = pk_run_n(c, lines, n, 3); break;
  case 4: hits = pk_run_n(c, lines, n, 4); break;
  case 5: hits = pk_run_n(c, lines, n, 5); break;
  case 6: hits = pk_run_n(c, lines, n, 6); break;
  case 7: hits = pk_run_n(c, lines, n, 7); break;
  case 8: hits = pk_run_n(c, lines, n, 8); break;
  default: engine_run(c, lines, next, base, n); return;
  }
  _Static_assert(CS_PACKED_WAYS == 8, "the cases above go up to 8");
  c->hits += hits;
  c->misses += n - hits;
  c->clock += n;
}

/* One access (the L2 replay), by the same choice. */
static int pol_access(cs_cache *c, uint64_t line) {
  if (!pk_packed(c)) return engine_access(c, line);
  uint64_t before = c->hits;
  pol_run(c, &line, NULL, 0, 1);
  return c->hits != before;
}
