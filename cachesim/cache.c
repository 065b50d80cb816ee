/*
** cache.c: creation of one simulated cache (cs_cache, cs_internal.h).
**
** A cs_cache is the state of one level of one unit under one config: the
** tags of sets * ways slots, the fill count of each set, the policy's three
** state arrays (sized by its ops table), its seeded generator and, for sets
** with more than CS_LINEAR_WAYS ways, a map from line address to slot.  The
** replay loop itself is in policy/engine.inc, compiled into each policy.
**
** cs_cache_create:
**   1. check the geometry and the policy's own needs (cs_cache_check);
**   2. allocate and clear the arrays; tags start at CS_NO_LINE;
**   3. let the policy set up its state (ops->reset).
*/
#include "cs_internal.h"

#include <stdlib.h>
#include <string.h>

static int is_pow2(uint64_t x) { return x && !(x & (x - 1)); }

/* Whether a cache of l can be made, without making it: the geometry
** (cs_level_check) and the policy's own needs (a power-of-two number of
** ways for tree-PLRU). */
cs_status cs_cache_check(const cs_level_cfg *l) {
  if (cs_level_check(l, NULL) != CS_OK || l->kind != CS_KIND_CACHE) return CS_E_GEOMETRY;
  const cs_policy_ops *ops = cs_level_policy(l);
  uint64_t sets = cs_level_sets(l);
  uint64_t ways = l->lines / sets;
  if ((ops->flags & CS_POL_POW2_WAYS) && !is_pow2(ways)) return CS_E_GEOMETRY;
  if (ways > UINT32_MAX - 1) return CS_E_LIMIT;
  return CS_OK;
}

/* The geometry of a cache of l (checked by cs_cache_check): sets, ways and
** the policy's set_state bytes per set. */
static void layout(const cs_level_cfg *l, uint64_t *sets, uint64_t *ways, size_t *set_bytes) {
  const cs_policy_ops *ops = cs_level_policy(l);
  *sets = cs_level_sets(l);
  *ways = l->lines / *sets;
  *set_bytes = ops->set_state * ((ops->flags & CS_POL_SET_PER_WAY) ? *ways : 1);
}

uint64_t cs_cache_state_bytes(const cs_level_cfg *l) {
  const cs_policy_ops *ops = cs_level_policy(l);
  uint64_t sets, ways;
  size_t set_bytes;
  layout(l, &sets, &ways, &set_bytes);
  const uint64_t slots = sets * ways;
  uint64_t b = slots * (sizeof(uint64_t) + ops->line_state) +
               sets * (sizeof(uint64_t) + sizeof(uint32_t) + set_bytes);
  if (ways > CS_LINEAR_WAYS) b += slots * 2 * 16; /* the map: about two 16-byte slots a line */
  return b;
}

cs_status cs_cache_create(const cs_level_cfg *l, cs_cache **out) {
  *out = NULL;
  cs_status st = cs_cache_check(l);                                    /* 1 */
  if (st) return st;
  const cs_policy_ops *ops = cs_level_policy(l);
  uint64_t sets, ways;
  size_t set_bytes;
  layout(l, &sets, &ways, &set_bytes);
  cs_cache *c = calloc(1, sizeof *c);                                  /* 2 */
  if (!c) return CS_E_NOMEM;
  c->ops = ops;
  c->sets = sets;
  c->ways = ways;
  c->set_pow2 = is_pow2(sets);
  c->set_shift = c->set_pow2 ? (unsigned)__builtin_ctzll(sets) : 0;
  c->index = l->index;
  c->rng = l->seed;
  uint64_t slots = sets * ways;
  c->set_bytes = set_bytes;
  c->tag = malloc(slots * sizeof *c->tag);
  c->fill = calloc(sets, sizeof *c->fill);
  c->last = calloc(sets, sizeof *c->last);
  c->line_state = calloc(slots * ops->line_state + 1, 1);
  c->set_state = calloc(sets * set_bytes + 1, 1);
  c->cache_state = calloc(ops->cache_state + 1, 1);
  if (ways > CS_LINEAR_WAYS) c->where = cs_map_create(slots);
  if (!c->tag || !c->fill || !c->last || !c->line_state || !c->set_state || !c->cache_state ||
      (ways > CS_LINEAR_WAYS && !c->where)) {
    cs_cache_free(c);
    return CS_E_NOMEM;
  }
  for (uint64_t i = 0; i < slots; i++) c->tag[i] = CS_NO_LINE;
  if (ops->reset) ops->reset(c);                                       /* 3 */
  *out = c;
  return CS_OK;
}

void cs_cache_free(cs_cache *c) {
  if (!c) return;
  free(c->tag);
  free(c->fill);
  free(c->last);
  free(c->line_state);
  free(c->set_state);
  free(c->cache_state);
  cs_map_free(c->where);
  free(c);
}
