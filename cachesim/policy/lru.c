/*
** lru.c: least recently used.
**
** Each set keeps its ways in a recency list (list.h): a hit or a fill moves
** the way to the head and the victim is the tail.  O(1) per access at any
** associativity.  LRU is a stack algorithm, so the one-pass curves
** (curve.c) give its misses at every size at once (CS_POL_LRU_STACK).
*/
#include <assert.h>

#include "list.h"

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
  cs_list_push_head(cs_list_links(c, set), cs_list_ends(c, set), (uint32_t)way);
}

#define OCTRACE_POLICY_HOOKS
#include "engine.inc"

const cs_policy_ops cs_policy_lru = {
  "lru", "least recently used: evict the line unused for longest",
  CS_POL_FILLS_FIRST | CS_POL_LRU_STACK,
  sizeof(cs_link), sizeof(cs_ends), 0, pol_reset, pol_run, pol_access,
};
