/*
** random.c: random replacement, seeded.
**
** The victim is a uniformly chosen way, drawn from the cache's splitmix64
** generator (cs_rand), which starts from the level's `seed` key (default
** 1).  The same seed gives the same misses on every machine and thread
** count, since each cache owns its generator.  No per-line state.
*/
#include "cs_internal.h"

static inline void pol_hit(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)c; (void)set; (void)way; (void)nu;
}
static inline uint64_t pol_victim(cs_cache *c, uint64_t set) {
  (void)set;
  /* Multiply-shift gives an unbiased-enough index without a division. */
  return (uint64_t)(((unsigned __int128)cs_rand(&c->rng) * c->ways) >> 64);
}
static inline void pol_fill(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)c; (void)set; (void)way; (void)nu;
}

#define OCTRACE_POLICY_HOOKS
#include "engine.inc"

const cs_policy_ops cs_policy_random = {
  "random", "random: evict a way drawn from the seeded generator",
  CS_POL_FILLS_FIRST, 0, 0, 0, NULL, pol_run, pol_access,
};
