/*
** bitplru.c: bit pseudo-LRU (MRU bits).
**
** Each way has one MRU bit (line_state, one byte) and each set a count of
** set bits (set_state, 8 bytes).  A hit or fill sets the way's bit; when
** that would make every bit of the set one, all the others are cleared
** first, so the set always has a zero bit.  The victim is the lowest way
** whose bit is zero.  O(1) for a hit, O(ways) for a victim or a clear.
** At two ways the only set bit after an access is the accessed way's, so
** the victim is LRU's (CS_POL_LRU_AT_2).
*/
#include "cs_internal.h"

static inline void bplru_touch(cs_cache *c, uint64_t set, uint64_t way) {
  uint8_t *mru = c->line_state + set * c->ways;
  uint64_t *count = (uint64_t *)(void *)c->set_state + set;
  if (mru[way]) return;
  if (*count + 1 == c->ways) {
    for (uint64_t w = 0; w < c->ways; w++) mru[w] = 0;
    *count = 0;
  }
  mru[way] = 1;
  ++*count;
}
static inline void pol_hit(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  bplru_touch(c, set, way);
}
static inline uint64_t pol_victim(cs_cache *c, uint64_t set) {
  const uint8_t *mru = c->line_state + set * c->ways;
  for (uint64_t w = 0; w < c->ways; w++)
    if (!mru[w]) return w;
  return 0;                          /* only when ways == 1 */
}
static inline void pol_fill(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  uint8_t *mru = c->line_state + set * c->ways;
  uint64_t *count = (uint64_t *)(void *)c->set_state + set;
  if (mru[way]) { mru[way] = 0; --*count; }   /* the evicted line's bit */
  bplru_touch(c, set, way);
}

#define OCTRACE_POLICY_HOOKS
#include "engine.inc"

const cs_policy_ops cs_policy_bitplru = {
  "bitplru", "bit pseudo-LRU: evict the lowest way whose MRU bit is clear",
  CS_POL_FILLS_FIRST | CS_POL_LRU_AT_2, 1, sizeof(uint64_t), 0, NULL, pol_run, pol_access,
};
