/*
** rrip_run.inc: the replay of an RRIP policy, written once for srrip.c,
** brrip.c and drrip.c.  Each includes rrip.h, defines pol_bimodal (see
** there) and then this file, which defines the engine's hooks from it,
** the packed replay of sets of at most RRIP_PACKED_WAYS ways, and pol_run
** and pol_access, which pick one of the two by the cache's way count.
*/
#ifndef OCTRACE_POLICY_RRIP_H
#error "include rrip.h and define pol_bimodal before rrip_run.inc"
#endif

#include <assert.h>

static inline void pol_hit(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  c->line_state[set * c->ways + way] = 0;
}
static inline uint64_t pol_victim(cs_cache *c, uint64_t set) {
  return rrip_victim(c, set);
}
static inline void pol_fill(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  c->line_state[set * c->ways + way] = (uint8_t)rrip_new_rrpv(c, pol_bimodal(c, set));
}

#define pol_run engine_run
#define pol_access engine_access
#define OCTRACE_POLICY_HOOKS
#include "engine.inc"
#undef pol_run
#undef pol_access

static inline uint32_t *rrip_word(cs_cache *c, uint64_t set) {
  return (uint32_t *)(void *)(c->set_state + set * sizeof(uint32_t));
}

/* One access to a packed set of W ways; returns 1 on a hit.  The steps are
** the engine's (engine.inc), on the word:
**   1. the way hit or filled last holds the line: a hit, its RRPV to 0;
**   2. else compare the line with the W tags: a hit, its RRPV to 0, and
**      it becomes the last way;
**   3. a miss: the next empty way while the set is filling, else the
**      victim (rrip_packed_victim); the line goes in with the RRPV that
**      pol_bimodal calls for, and its way becomes the last way. */
static inline __attribute__((always_inline)) int rrip_packed(cs_cache *c, uint64_t line,
                                                             const unsigned W) {
  const uint64_t set = cs_cache_set(c, line);
  uint64_t *t = c->tag + set * W;
  uint32_t *wp = rrip_word(c, set), w = *wp;
  const unsigned last = (w >> 16) & 15;
  if (t[last] == line) {                                     /* 1 */
    *wp = w & ~(3u << (2 * last));
    return 1;
  }
  unsigned m = 0;                                            /* 2 */
#pragma GCC unroll 8
  for (unsigned i = 0; i < W; i++) m |= (unsigned)(t[i] == line) << i;
  unsigned way;
  if (m) {
    way = (unsigned)__builtin_ctz(m);
    *wp = (w & ~(3u << (2 * way)) & ~(15u << 16)) | way << 16;
    return 1;
  }
  const unsigned fill = (w >> 20) & 15;                      /* 3 */
  if (fill < W) {
    way = fill;
    w += 1u << 20;
  } else {
    way = rrip_packed_victim(&w, W);
  }
  assert(way < W);
  t[way] = line;
  const unsigned v = rrip_new_rrpv(c, pol_bimodal(c, set));
  *wp = (w & ~(3u << (2 * way)) & ~(15u << 16)) | v << (2 * way) | way << 16;
  return 0;
}

static inline __attribute__((always_inline)) uint64_t rrip_packed_n(cs_cache *c,
                                                                    const uint64_t *lines,
                                                                    size_t n, const unsigned W) {
  uint64_t hits = 0;
  for (size_t k = 0; k < n; k++) hits += (uint64_t)rrip_packed(c, lines[k], W);
  return hits;
}

/* Replay: the packed instance for the way count, or the engine. */
static void pol_run(cs_cache *c, const uint64_t *lines, const uint64_t *next, uint64_t base,
                    size_t n) {
  uint64_t hits;
  switch (CS_RRIP_BITS == 2 ? c->ways : 0) {
  case 1: hits = rrip_packed_n(c, lines, n, 1); break;
  case 2: hits = rrip_packed_n(c, lines, n, 2); break;
  case 3: hits = rrip_packed_n(c, lines, n, 3); break;
  case 4: hits = rrip_packed_n(c, lines, n, 4); break;
  case 5: hits = rrip_packed_n(c, lines, n, 5); break;
  case 6: hits = rrip_packed_n(c, lines, n, 6); break;
  case 7: hits = rrip_packed_n(c, lines, n, 7); break;
  case 8: hits = rrip_packed_n(c, lines, n, 8); break;
  default: engine_run(c, lines, next, base, n); return;
  }
  _Static_assert(RRIP_PACKED_WAYS == 8, "the cases above go up to 8");
  c->hits += hits;
  c->misses += n - hits;
  c->clock += n;
}

/* One access (the L2 replay), by the same choice. */
static int pol_access(cs_cache *c, uint64_t line) {
  if (CS_RRIP_BITS != 2 || c->ways > RRIP_PACKED_WAYS) return engine_access(c, line);
  uint64_t before = c->hits;
  pol_run(c, &line, NULL, 0, 1);
  return c->hits != before;
}
