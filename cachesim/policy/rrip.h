/*
** rrip.h: re-reference interval prediction (Jaleel et al., ISCA 2010),
** shared by srrip.c, brrip.c and drrip.c.
**
** Each way holds an RRPV, a CS_RRIP_BITS-bit prediction of how far away
** its next use is (line_state, one byte).  A hit sets it to 0 (hit
** priority).  The victim is the lowest way at the largest value
** CS_RRIP_MAX; if no way is there, every RRPV of the set is aged by the
** same amount until one is (one pass: add CS_RRIP_MAX - the largest).
** What differs between the three is the RRPV of a new line:
**   SRRIP  CS_RRIP_MAX - 1 (a "long" interval);
**   BRRIP  CS_RRIP_MAX, except one line in CS_RRIP_EPSILON at MAX - 1;
**   DRRIP  one of the two, chosen per set by set dueling (drrip.c).
*/
#ifndef OCTRACE_POLICY_RRIP_H
#define OCTRACE_POLICY_RRIP_H

#include "cs_internal.h"

/* Bits per RRPV.  Default 2, the paper's choice; 1 bit makes SRRIP into
** NRU, more bits tell more distances apart. */
#define CS_RRIP_BITS 2
#define CS_RRIP_MAX ((1u << CS_RRIP_BITS) - 1)
/* BRRIP's chance of a long (MAX - 1) insertion is 1 / CS_RRIP_EPSILON.
** Default 32, as in the paper. */
#define CS_RRIP_EPSILON 32

static inline void rrip_hit(cs_cache *c, uint64_t set, uint64_t way) {
  c->line_state[set * c->ways + way] = 0;
}
static inline uint64_t rrip_victim(cs_cache *c, uint64_t set) {
  uint8_t *rrpv = c->line_state + set * c->ways;
  uint64_t best = 0;
  for (uint64_t w = 0; w < c->ways; w++) {
    if (rrpv[w] == CS_RRIP_MAX) return w;
    if (rrpv[w] > rrpv[best]) best = w;
  }
  uint8_t age = (uint8_t)(CS_RRIP_MAX - rrpv[best]);
  for (uint64_t w = 0; w < c->ways; w++) rrpv[w] = (uint8_t)(rrpv[w] + age);
  return best;
}
static inline void rrip_insert(cs_cache *c, uint64_t set, uint64_t way, int bimodal) {
  uint8_t v = CS_RRIP_MAX - 1;
  if (bimodal && cs_rand(&c->rng) % CS_RRIP_EPSILON != 0) v = CS_RRIP_MAX;
  c->line_state[set * c->ways + way] = v;
}

#endif /* OCTRACE_POLICY_RRIP_H */
