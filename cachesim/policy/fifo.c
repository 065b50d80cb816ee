/*
** fifo.c: first in, first out.
**
** Lines leave a set in the order they came in, whatever the hits.  Since
** the engine fills the empty ways in way order, the insertion order of a
** full set is cyclic, and a per-set hand (set_state, 8 bytes) pointing at
** the oldest way is the whole state: the victim is the hand, which then
** moves on by one.  O(1) per access.
*/
#include "cs_internal.h"

static inline void pol_hit(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)c; (void)set; (void)way; (void)nu;
}
static inline uint64_t pol_victim(cs_cache *c, uint64_t set) {
  uint64_t *hand = (uint64_t *)(void *)c->set_state + set;
  uint64_t w = *hand;
  *hand = w + 1 == c->ways ? 0 : w + 1;
  return w;
}
static inline void pol_fill(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)c; (void)set; (void)way; (void)nu;
}

#define OCTRACE_POLICY_HOOKS
#include "engine.inc"

const cs_policy_ops cs_policy_fifo = {
  "fifo", "first in, first out: evict the line that came in first",
  CS_POL_FILLS_FIRST, 0, sizeof(uint64_t), 0, NULL, pol_run, pol_access,
};
