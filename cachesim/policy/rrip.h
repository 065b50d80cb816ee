/*
** rrip.h: re-reference interval prediction (Jaleel et al., ISCA 2010),
** shared by srrip.c, brrip.c and drrip.c.
**
** Each way holds an RRPV, a CS_RRIP_BITS-bit prediction of how far away
** its next use is.  A hit sets it to 0 (hit priority).  The victim is the
** lowest way at the largest value CS_RRIP_MAX; if no way is there, every
** RRPV of the set is aged by the same amount until one is (one pass: add
** CS_RRIP_MAX - the largest).  What differs between the three is the RRPV
** of a new line:
**   SRRIP  CS_RRIP_MAX - 1 (a "long" interval);
**   BRRIP  CS_RRIP_MAX, except one line in CS_RRIP_EPSILON at MAX - 1;
**   DRRIP  one of the two, chosen per set by set dueling (drrip.c).
**
** Layout of a policy file: it includes this header, defines
**
**   static inline int pol_bimodal(cs_cache *c, uint64_t set)
**
** which is called once for every miss of `set` (in the order of the
** misses, so that a policy may keep state there: DRRIP's PSEL) and says
** whether the new line enters as BRRIP (1) or as SRRIP (0), and then
** includes rrip_run.inc, which builds the replay from it: sets of at most
** 8 ways keep their RRPVs in one packed word (packed.inc), 2 bits a way,
** with the victim found by bit tricks on the word (rrip_packed_victim);
** larger sets go through the engine with one byte of line_state a way.
*/
#ifndef OCTRACE_POLICY_RRIP_H
#define OCTRACE_POLICY_RRIP_H

#include "cs_internal.h"

/* Bits per RRPV.  Default 2, the paper's choice; 1 bit makes SRRIP into
** NRU, more bits tell more distances apart.  The packed sets need 2 (other
** widths replay every geometry through the engine). */
#define CS_RRIP_BITS 2
#define CS_RRIP_MAX ((1u << CS_RRIP_BITS) - 1)
/* BRRIP's chance of a long (MAX - 1) insertion is 1 / CS_RRIP_EPSILON.
** Default 32, as in the paper. */
#define CS_RRIP_EPSILON 32

/* The RRPV of a new line. */
static inline unsigned rrip_new_rrpv(cs_cache *c, int bimodal) {
  unsigned v = CS_RRIP_MAX - 1;
  if (bimodal && cs_rand(&c->rng) % CS_RRIP_EPSILON != 0) v = CS_RRIP_MAX;
  return v;
}

/* The engine's victim: the lowest way at MAX, after ageing the set. */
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

/* The packed victim of W ways, the same one rrip_victim picks: the lowest
** way at 3 if any, else the lowest way at the largest value v, after
** adding 3 - v to the W RRPVs of the word (no field overflows: each is at
** most v).  Fields above W are zero and stay so. */
static inline unsigned rrip_packed_victim(uint32_t *w, unsigned W) {
  const uint32_t fm = 0x5555u & (W >= 8 ? 0xFFFFu : (1u << (2 * W)) - 1);
  const uint32_t r = *w & 0xFFFFu;
  const uint32_t m3 = r & (r >> 1) & 0x5555u;
  if (m3) return (unsigned)__builtin_ctz(m3) >> 1;
  const uint32_t m2 = (r >> 1) & ~r & fm, m1 = r & ~(r >> 1) & fm;
  unsigned age = 3;
  uint32_t at = fm;              /* every RRPV is 0: the lowest way */
  if (m2) { age = 1; at = m2; } else if (m1) { age = 2; at = m1; }
  *w += age * fm;
  return (unsigned)__builtin_ctz(at) >> 1;
}

#endif /* OCTRACE_POLICY_RRIP_H */
