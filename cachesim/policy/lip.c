/*
** lip.c: LRU insertion policy (Qureshi et al., ISCA 2007).
**
** LRU's recency list (list.h), except that a new line enters at the LRU
** end instead of the MRU end: it is the next victim unless it is hit
** first, which then moves it to the head as in LRU.  Protects a working
** set from a stream of single-use lines.  O(1) per access.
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
  cs_list_push_tail(cs_list_links(c, set), cs_list_ends(c, set), (uint32_t)way);
}

#define OCTRACE_POLICY_HOOKS
#include "engine.inc"

const cs_policy_ops cs_policy_lip = {
  "lip", "LRU insertion: new lines enter at the LRU end, hits move to MRU",
  CS_POL_FILLS_FIRST, sizeof(cs_link), sizeof(cs_ends), 0, pol_reset, pol_run, pol_access,
};
