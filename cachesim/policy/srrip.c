/*
** srrip.c: SRRIP: every new line enters with RRPV CS_RRIP_MAX - 1.
** The rest of the policy is in rrip.h and rrip_run.inc.
*/
#include "rrip.h"

static inline int pol_bimodal(cs_cache *c, uint64_t set) {
  (void)c;
  (void)set;
  return 0;
}

#include "rrip_run.inc"

/* set_state: the packed word of sets of at most CS_PACKED_WAYS ways;
** line_state: the engine's RRPV byte per way. */
const cs_policy_ops cs_policy_srrip = {
  "srrip", "static RRIP: new lines get a long re-reference prediction (RRPV 2 of 3)",
  CS_POL_FILLS_FIRST, 1, sizeof(uint32_t), 0, NULL, pol_run, pol_access,
};
