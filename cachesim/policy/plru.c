/*
** plru.c: tree pseudo-LRU.
**
** The ways of a set are the leaves of a binary tree whose ways-1 internal
** nodes hold one bit each (set_state, one byte per node, heap order: node
** 1 is the root, the children of n are 2n and 2n+1, and leaf w is node
** ways + w).  A bit says which half was used less recently: 0 the left,
** 1 the right.  A hit or fill walks from the leaf to the root and points
** every bit away from the path; the victim is found by following the bits
** from the root.  O(log ways).  Needs a power-of-two number of ways
** (cs_cache_create rejects others).  At two ways the one bit points away
** from the way used last, so the victim is LRU's (CS_POL_LRU_AT_2).
*/
#include "cs_internal.h"

static inline void plru_touch(cs_cache *c, uint64_t set, uint64_t way) {
  uint8_t *bit = c->set_state + set * c->ways;   /* node n at bit[n] */
  for (uint64_t n = c->ways + way; n > 1; n >>= 1)
    bit[n >> 1] = (uint8_t)!(n & 1);   /* came from the left: point right */
}
static inline void pol_hit(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  plru_touch(c, set, way);
}
static inline uint64_t pol_victim(cs_cache *c, uint64_t set) {
  const uint8_t *bit = c->set_state + set * c->ways;
  uint64_t n = 1;
  while (n < c->ways) n = 2 * n + bit[n];
  return n - c->ways;
}
static inline void pol_fill(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  plru_touch(c, set, way);
}

#define OCTRACE_POLICY_HOOKS
#include "engine.inc"

/* set_state is sized per way (ways bytes per set, node 0 unused), so the
** ops table gives 1 here and cs_cache_create multiplies by ways for the
** policies flagged CS_POL_SET_PER_WAY. */
const cs_policy_ops cs_policy_plru = {
  "plru", "tree pseudo-LRU: follow one bit per tree node to the older half",
  CS_POL_FILLS_FIRST | CS_POL_SET_PER_WAY | CS_POL_POW2_WAYS | CS_POL_LRU_AT_2, 0, 1, 0, NULL,
  pol_run, pol_access,
};
