/*
** nru.c: not recently used.
**
** One reference bit per way (line_state, one byte), set by a hit or a fill.
** The victim is the lowest way whose bit is clear; when every bit is set,
** all are cleared first and way 0 is taken.  This is the 1-bit RRIP of
** Jaleel et al.; it differs from bitplru.c in when the bits are cleared
** (at the victim search here, at the access that fills the last bit there).
** Sets of at most 8 ways keep the bits in one packed word (packed.inc).
*/
#include "cs_internal.h"

static inline void pol_hit(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  c->line_state[set * c->ways + way] = 1;
}
static inline uint64_t pol_victim(cs_cache *c, uint64_t set) {
  uint8_t *ref = c->line_state + set * c->ways;
  for (uint64_t w = 0; w < c->ways; w++)
    if (!ref[w]) return w;
  for (uint64_t w = 0; w < c->ways; w++) ref[w] = 0;
  return 0;
}
static inline void pol_fill(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  c->line_state[set * c->ways + way] = 1;
}

/* The packed word (packed.inc) of a set of at most 8 ways: way i's
** reference bit is bit i. */
static inline void pk_hit(cs_cache *c, uint64_t set, uint32_t *w, unsigned way, unsigned W) {
  (void)c; (void)set; (void)W;
  *w |= 1u << way;
}
static inline unsigned pk_victim(cs_cache *c, uint64_t set, uint32_t *w, unsigned W) {
  (void)c; (void)set;
  const uint32_t all = (1u << W) - 1, ref = *w & all;
  if (ref != all) return (unsigned)__builtin_ctz(~ref);
  *w &= ~all;
  return 0;
}
static inline void pk_fill(cs_cache *c, uint64_t set, uint32_t *w, unsigned way, unsigned W) {
  pk_hit(c, set, w, way, W);
}

#define OCTRACE_POLICY_HOOKS
#include "packed.inc"

/* line_state: the engine's reference byte per way; set_state: the packed
** word of small sets. */
const cs_policy_ops cs_policy_nru = {
  "nru", "not recently used: evict the lowest way whose reference bit is clear",
  CS_POL_FILLS_FIRST, 1, sizeof(uint32_t), 0, NULL, pol_run, pol_access,
};
