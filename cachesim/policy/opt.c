/*
** opt.c: Belady's optimal replacement (MIN).
**
** The victim is the way whose line is next used farthest in the future
** (never used again counts as farthest; ties go to the lowest way).  Each
** way holds its line's next-use index (line_state, 8 bytes), taken from the
** next-use table the runner computes in a backward pass over the level's
** stream (run.c).  Victim search is O(ways); hits are O(1).
**
** OPT here always inserts the missing line (no bypass), which is the
** classical MIN bound for a demand-fetch cache; it is the lower bound of
** every policy in this registry.
*/
#include "cs_internal.h"

static inline void pol_hit(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  ((uint64_t *)(void *)c->line_state)[set * c->ways + way] = nu;
}
static inline uint64_t pol_victim(cs_cache *c, uint64_t set) {
  const uint64_t *next = (const uint64_t *)(void *)c->line_state + set * c->ways;
  uint64_t best = 0;
  for (uint64_t w = 0; w < c->ways; w++) {
    if (next[w] == UINT64_MAX) return w;
    if (next[w] > next[best]) best = w;
  }
  return best;
}
static inline void pol_fill(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  ((uint64_t *)(void *)c->line_state)[set * c->ways + way] = nu;
}

#define OCTRACE_POLICY_HOOKS
#define OCTRACE_POLICY_NEXT_USE
#include "engine.inc"

const cs_policy_ops cs_policy_opt = {
  "opt", "Belady's OPT: evict the line next used farthest in the future",
  CS_POL_FILLS_FIRST | CS_POL_NEXT_USE, sizeof(uint64_t), 0, 0, NULL, pol_run, pol_access,
};
