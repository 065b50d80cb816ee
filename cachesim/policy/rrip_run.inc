/*
** rrip_run.inc: the replay of an RRIP policy, written once for srrip.c,
** brrip.c and drrip.c.  Each includes rrip.h, defines pol_bimodal (see
** there) and then this file, which defines from it the engine's hooks and
** the packed ones (packed.inc: sets of at most 8 ways keep their 2-bit
** RRPVs in one word), and includes packed.inc for pol_run and pol_access.
*/
#ifndef OCTRACE_POLICY_RRIP_H
#error "include rrip.h and define pol_bimodal before rrip_run.inc"
#endif

static inline void pol_hit(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  c->line_state[set * c->ways + way] = 0;
}
static inline uint64_t pol_victim(cs_cache *c, uint64_t set) {
  return rrip_victim(c, set);
}
static inline void pol_fill(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  c->line_state[set * c->ways + way] = (uint8_t)rrip_new_rrpv(c, pol_bimodal(c, set));
}

/* The packed word: way i's RRPV in bits 2i, 2i+1. */
static inline void pk_hit(cs_cache *c, uint64_t set, uint32_t *w, unsigned way, unsigned W) {
  (void)c; (void)set; (void)W;
  *w &= ~(3u << (2 * way));
}
static inline unsigned pk_victim(cs_cache *c, uint64_t set, uint32_t *w, unsigned W) {
  (void)c; (void)set;
  return rrip_packed_victim(w, W);
}
static inline void pk_fill(cs_cache *c, uint64_t set, uint32_t *w, unsigned way, unsigned W) {
  (void)W;
  const unsigned v = rrip_new_rrpv(c, pol_bimodal(c, set));
  *w = (*w & ~(3u << (2 * way))) | v << (2 * way);
}

#define PK_ENABLED (CS_RRIP_BITS == 2)
#define OCTRACE_POLICY_HOOKS
#include "packed.inc"
