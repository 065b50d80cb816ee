/*
** brrip.c: BRRIP: a new line enters with RRPV CS_RRIP_MAX, one in CS_RRIP_EPSILON
** with CS_RRIP_MAX - 1 (the cache's seeded generator decides).
** The rest of the policy is in rrip.h and rrip_run.inc.
*/
#include "rrip.h"

static inline int pol_bimodal(cs_cache *c, uint64_t set) {
  (void)c;
  (void)set;
  return 1;
}

#include "rrip_run.inc"

/* State as srrip.c's. */
const cs_policy_ops cs_policy_brrip = {
  "brrip", "bimodal RRIP: new lines get a distant prediction, 1 in 32 a long one",
  CS_POL_FILLS_FIRST, 1, sizeof(uint32_t), 0, NULL, pol_run, pol_access,
};
