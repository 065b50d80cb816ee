/*
** cache.c: creation of one simulated cache (cs_cache, cs_internal.h).
**
** A cs_cache is the state of one level of one unit under one config: the
** tags of sets * ways slots, the fill count of each set, the policy's three
** state arrays (sized by its ops table), its seeded generator and, for sets
** with more than CS_LINEAR_WAYS ways, a map from line address to slot.  The
** replay loop itself is in policy/engine.inc, compiled into each policy.
**
** The arrays live in one block (layout()): the cache's own (cs_big_calloc,
** huge pages from 2 MiB on), or a slice of an arena the caller owns
** (cs_cache_create_in: the runner puts all the caches of a run in one, so
** that many small caches are first touched in huge pages too).
**
** cs_cache_create_in:
**   1. check the geometry and the policy's own needs (cs_cache_check);
**   2. lay the arrays out in the block (allocating it when not given);
**   3. start them as cs_cache_reset does (every way empty, the policy's
**      own start), which also takes a cache back there for the runner's
**      next unit without allocating again.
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

/* The geometry of a cache of l (checked by cs_cache_check) and the
** layout of its arrays in one block: bytes of each array (each rounded up
** to a cache line, so every array starts on one) in the order tag, fill,
** last, line_state, set_state, cache_state. */
typedef struct layout_t {
  uint64_t sets, ways;           /* the geometry */
  size_t set_bytes;              /* set_state bytes a set */
  size_t part[6];                /* bytes of each array, rounded */
  size_t total;                  /* their sum */
} layout_t;

static size_t round64(uint64_t b) { return (size_t)((b + 63) & ~(uint64_t)63); }

static void layout(const cs_level_cfg *l, layout_t *y) {
  const cs_policy_ops *ops = cs_level_policy(l);
  y->sets = cs_level_sets(l);
  y->ways = l->lines / y->sets;
  y->set_bytes = ops->set_state * ((ops->flags & CS_POL_SET_PER_WAY) ? y->ways : 1);
  const uint64_t slots = y->sets * y->ways;
  y->part[0] = round64(slots * sizeof(uint64_t));
  y->part[1] = round64(y->sets * sizeof(uint64_t));
  y->part[2] = round64(y->sets * sizeof(uint32_t));
  y->part[3] = round64(slots * ops->line_state);
  y->part[4] = round64(y->sets * y->set_bytes);
  y->part[5] = round64(ops->cache_state);
  y->total = 0;
  for (int k = 0; k < 6; k++) y->total += y->part[k];
}

size_t cs_cache_block_bytes(const cs_level_cfg *l) {
  layout_t y;
  layout(l, &y);
  return y.total;
}

uint64_t cs_cache_state_bytes(const cs_level_cfg *l) {
  layout_t y;
  layout(l, &y);
  uint64_t b = y.total;
  if (y.ways > CS_LINEAR_WAYS)
    b += y.sets * y.ways * 2 * 16;           /* the map: about two 16-byte slots a line */
  return b;
}

cs_status cs_cache_create_in(const cs_level_cfg *l, void *block, cs_cache **out) {
  *out = NULL;
  cs_status st = cs_cache_check(l);                                    /* 1 */
  if (st) return st;
  const cs_policy_ops *ops = cs_level_policy(l);
  layout_t y;
  layout(l, &y);
  cs_cache *c = calloc(1, sizeof *c);                                  /* 2 */
  if (!c) return CS_E_NOMEM;
  c->ops = ops;
  c->sets = y.sets;
  c->ways = y.ways;
  c->set_pow2 = is_pow2(y.sets);
  c->set_shift = c->set_pow2 ? (unsigned)__builtin_ctzll(y.sets) : 0;
  c->index = l->index;
  c->seed = l->seed;
  c->set_bytes = y.set_bytes;
  c->block_bytes = y.total;
  c->owns_block = block == NULL;
  c->block = block ? block : cs_big_calloc(y.total);
  if (y.ways > CS_LINEAR_WAYS) c->where = cs_map_create(y.sets * y.ways);
  if (!c->block || (y.ways > CS_LINEAR_WAYS && !c->where)) {
    cs_cache_free(c);
    return CS_E_NOMEM;
  }
  char *at = c->block;
  c->tag = (uint64_t *)(void *)at;
  at += y.part[0];
  c->fill = (uint64_t *)(void *)at;
  at += y.part[1];
  c->last = (uint32_t *)(void *)at;
  at += y.part[2];
  c->line_state = (uint8_t *)at;
  at += y.part[3];
  c->set_state = (uint8_t *)at;
  at += y.part[4];
  c->cache_state = (uint8_t *)at;
  cs_cache_reset(c);                                                   /* 3 */
  *out = c;
  return CS_OK;
}

cs_status cs_cache_create(const cs_level_cfg *l, cs_cache **out) {
  return cs_cache_create_in(l, NULL, out);
}

void cs_cache_free(cs_cache *c) {
  if (!c) return;
  if (c->owns_block) cs_big_free(c->block, c->block_bytes);
  cs_map_free(c->where);
  free(c);
}

/* Steps: 1. every way empty, the policy's arrays zero, the map empty;
** 2. the generator at its seed, the counters at 0; 3. the policy's own
** start (ops->reset). */
void cs_cache_reset(cs_cache *c) {
  const cs_policy_ops *ops = c->ops;
  const uint64_t slots = c->sets * c->ways;
  for (uint64_t i = 0; i < slots; i++) c->tag[i] = CS_NO_LINE;       /* 1 */
  memset(c->fill, 0, c->sets * sizeof *c->fill);
  memset(c->last, 0, c->sets * sizeof *c->last);
  memset(c->line_state, 0, slots * ops->line_state);
  memset(c->set_state, 0, c->sets * c->set_bytes);
  memset(c->cache_state, 0, ops->cache_state);
  if (c->where) cs_map_clear(c->where);
  c->rng = c->seed;                                                    /* 2 */
  c->clock = 0;
  c->hits = c->misses = 0;
  if (ops->reset) ops->reset(c);                                       /* 3 */
}

