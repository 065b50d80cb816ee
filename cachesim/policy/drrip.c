/*
** drrip.c: dynamic RRIP with set dueling (Jaleel et al., ISCA 2010).
**
** Two small groups of leader sets always insert as SRRIP and as BRRIP
** (rrip.h); every miss in an SRRIP leader moves a saturating counter PSEL
** up, every miss in a BRRIP leader moves it down, and the other (follower)
** sets insert as BRRIP while PSEL's top bit is set, else as SRRIP.
**
** Leaders: set s is an SRRIP leader when s % CS_DRRIP_SPACING == 0 and a
** BRRIP leader when s % CS_DRRIP_SPACING == CS_DRRIP_SPACING / 2.  A cache
** with a single set (fully associative) has only the SRRIP leader and so
** behaves as SRRIP; with fewer than CS_DRRIP_SPACING / 2 + 1 sets the same
** holds.  The cache_state is PSEL (4 bytes).  The rest of the policy is
** in rrip.h and rrip_run.inc.
*/
#include "rrip.h"

/* Distance between leader sets of one kind.  Default 32, which with 1024
** or more sets gives the paper's 32 leaders of each kind; smaller spacing
** learns faster and leaves fewer followers. */
#define CS_DRRIP_SPACING 32
/* PSEL width in bits.  Default 10 (the paper's); it starts at the middle
** minus one, so followers start as SRRIP. */
#define CS_DRRIP_PSEL_BITS 10
#define CS_DRRIP_PSEL_MAX ((1u << CS_DRRIP_PSEL_BITS) - 1)

static void pol_reset(cs_cache *c) {
  *(uint32_t *)(void *)c->cache_state = (CS_DRRIP_PSEL_MAX >> 1);
}

/* Called for every miss of `set` (rrip.h): a miss in a leader moves PSEL,
** then the set's kind (or, for a follower, PSEL's top bit) says how the
** new line enters. */
static inline int pol_bimodal(cs_cache *c, uint64_t set) {
  uint32_t *psel = (uint32_t *)(void *)c->cache_state;
  uint64_t r = set % CS_DRRIP_SPACING;
  if (r == 0) {                                  /* SRRIP leader missed */
    if (*psel < CS_DRRIP_PSEL_MAX) ++*psel;
    return 0;
  }
  if (r == CS_DRRIP_SPACING / 2) {               /* BRRIP leader missed */
    if (*psel > 0) --*psel;
    return 1;
  }
  /* Followers; without a BRRIP leader (few sets) they stay SRRIP. */
  return c->sets > CS_DRRIP_SPACING / 2 && ((*psel >> (CS_DRRIP_PSEL_BITS - 1)) & 1);
}

#include "rrip_run.inc"

/* State as srrip.c's, and PSEL in cache_state. */
const cs_policy_ops cs_policy_drrip = {
  "drrip", "dynamic RRIP: set dueling picks SRRIP or BRRIP insertion",
  CS_POL_FILLS_FIRST, 1, sizeof(uint32_t), sizeof(uint32_t), pol_reset, pol_run, pol_access,
};
