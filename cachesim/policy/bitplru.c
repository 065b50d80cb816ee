/*
** bitplru.c: bit pseudo-LRU (MRU bits).
**
** Each way has one MRU bit (line_state, one byte) and each set a count of
** set bits (set_state, 8 bytes).  A hit or fill sets the way's bit; when
** that would make every bit of the set one, all the others are cleared
** first, so the set always has a zero bit.  The victim is the lowest way
** whose bit is zero.  O(1) for a hit, O(ways) for a victim or a clear.
** Sets of at most 8 ways keep the bits in one packed word (packed.inc).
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

/* The packed word (packed.inc) of a set of at most 8 ways: way i's MRU
** bit is bit i, and the count of set bits is their popcount. */
static inline void pk_touch(uint32_t *w, unsigned way, unsigned W) {
  const uint32_t all = (1u << W) - 1, b = 1u << way;
  if (*w & b) return;
  if (cs_popcount64(*w & all) + 1 == W) *w &= ~all;
  *w |= b;
}
static inline void pk_hit(cs_cache *c, uint64_t set, uint32_t *w, unsigned way, unsigned W) {
  (void)c; (void)set;
  pk_touch(w, way, W);
}
static inline unsigned pk_victim(cs_cache *c, uint64_t set, uint32_t *w, unsigned W) {
  (void)c; (void)set;
  const uint32_t all = (1u << W) - 1, mru = *w & all;
  return mru == all ? 0 : (unsigned)__builtin_ctz(~mru);   /* all: W == 1 */
}
static inline void pk_fill(cs_cache *c, uint64_t set, uint32_t *w, unsigned way, unsigned W) {
  (void)c; (void)set;
  *w &= ~(1u << way);                         /* the evicted line's bit */
  pk_touch(w, way, W);
}

#define OCTRACE_POLICY_HOOKS
#include "packed.inc"

const cs_policy_ops cs_policy_bitplru = {
  "bitplru", "bit pseudo-LRU: evict the lowest way whose MRU bit is clear",
  CS_POL_FILLS_FIRST | CS_POL_LRU_AT_2, 1, sizeof(uint64_t), 0, NULL, pol_run, pol_access,
};
