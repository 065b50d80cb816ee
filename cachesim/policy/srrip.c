/*
** srrip.c: SRRIP: every new line enters with RRPV CS_RRIP_MAX - 1.
** The rest of the policy is in rrip.h.
*/
#include "rrip.h"

static inline void pol_hit(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  rrip_hit(c, set, way);
}
static inline uint64_t pol_victim(cs_cache *c, uint64_t set) {
  return rrip_victim(c, set);
}
static inline void pol_fill(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  rrip_insert(c, set, way, 0);
}

#define OCTRACE_POLICY_HOOKS
#include "engine.inc"

const cs_policy_ops cs_policy_srrip = {
  "srrip", "static RRIP: new lines get a long re-reference prediction (RRPV 2 of 3)",
  CS_POL_FILLS_FIRST, 1, 0, 0, NULL, pol_run, pol_access,
};
