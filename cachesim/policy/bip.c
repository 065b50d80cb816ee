/*
** bip.c: bimodal insertion policy (Qureshi et al., ISCA 2007).
**
** LIP (lip.c), except that one new line in CS_BIP_EPSILON enters at the MRU
** end, chosen by the cache's seeded generator, so that a working set that
** changes can still get in.  O(1) per access.
*/
#include <assert.h>

#include "list.h"

/* The chance of an MRU insertion is 1 / CS_BIP_EPSILON.  Default 32, the
** paper's 1/32; a larger value makes BIP closer to LIP. */
#define CS_BIP_EPSILON 32

static void pol_reset(cs_cache *c) { cs_list_reset(c); }

static inline void pol_hit(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  cs_list_touch(c, set, way);
}
static inline uint64_t pol_victim(cs_cache *c, uint64_t set) {
  return cs_list_pop_tail(c, set);
}
static inline void pol_fill(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  cs_link *l = cs_list_links(c, set);
  cs_ends *e = cs_list_ends(c, set);
  if (cs_rand(&c->rng) % CS_BIP_EPSILON == 0)
    cs_list_push_head(l, e, (uint32_t)way);
  else
    cs_list_push_tail(l, e, (uint32_t)way);
}

#define OCTRACE_POLICY_HOOKS
#include "engine.inc"

const cs_policy_ops cs_policy_bip = {
  "bip", "bimodal insertion: LIP, but 1 new line in 32 enters at MRU",
  CS_POL_FILLS_FIRST, sizeof(cs_link), sizeof(cs_ends), 0, pol_reset, pol_run, pol_access,
};
