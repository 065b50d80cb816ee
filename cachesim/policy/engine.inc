/*
** engine.inc: the replay loop of a set-associative cache, as a template.
**
** Every policy file defines three static inline hooks and then includes
** this file, which defines `static void pol_run(...)` and `static int
** pol_access(...)`, the functions its ops table points at.  The loop is compiled once per policy with the hooks
** inlined, so the hot path has no indirect call per access:
**
**   pol_hit(c, set, way, nu)   line `way` of `set` was hit;
**   pol_victim(c, set)         the way to evict from a full set;
**   pol_fill(c, set, way, nu)  the missing line was just put in `way`.
**
** `nu` is the access's next use: next[k], the index in the level's whole
** stream of the next access to the same line (UINT64_MAX if none), when the
** policy file defines OCTRACE_POLICY_NEXT_USE (and flags CS_POL_NEXT_USE);
** otherwise next may be NULL and nu is 0.
**
** The loop, per access k of lines[0..n):
**   1. find the set, and the way holding the line: first the way the set
**      last hit or filled (octree reads come back to what was just read,
**      so this is where most hits are, and it saves the scan's
**      mispredicted exit), then a linear scan of the set's tags when ways
**      <= CS_LINEAR_WAYS, else the `where` map.  The order of the search
**      changes no outcome;
**   2. on a hit, count it and call pol_hit;
**   3. on a miss, count it; take the set's next empty way if there is one
**      (so every policy fills empty ways first, in way order: the property
**      CS_POL_FILLS_FIRST promises), else ask pol_victim; put the line in
**      the way (updating `where`) and call pol_fill.
*/
#ifndef OCTRACE_POLICY_HOOKS
#error "define the policy hooks and OCTRACE_POLICY_HOOKS before including engine.inc"
#endif

#include <assert.h>

static inline int pol_one(cs_cache *c, const uint64_t line, const uint64_t nu) {
  const uint64_t ways = c->ways;
  const uint64_t set = cs_cache_set(c, line);    /* 1 */
  uint64_t *tag = c->tag + set * ways;
  uint64_t way = ways;
  const uint32_t guess = c->last[set];
  if (tag[guess] == line) {
    way = guess;                       /* the set's last way: most hits */
  } else if (ways <= CS_LINEAR_WAYS) {
    for (uint64_t w = 0; w < ways; w++)
      if (tag[w] == line) { way = w; break; }
  } else {
    const uint64_t *slot = cs_map_find(c->where, line);
    if (slot) way = *slot - set * ways;
  }
  if (way < ways) {                              /* 2 */
    c->last[set] = (uint32_t)way;
    pol_hit(c, set, way, nu);
    return 1;
  }
  if (c->fill[set] < ways) {                     /* 3 */
    way = c->fill[set]++;
  } else {
    way = pol_victim(c, set);
    assert(way < ways);
    if (c->where) cs_map_erase(c->where, tag[way]);
  }
  tag[way] = line;
  if (c->where) {
    uint64_t *slot = cs_map_upsert(c->where, line, set * ways + way, NULL);
    assert(slot);
    (void)slot;
  }
  c->last[set] = (uint32_t)way;
  pol_fill(c, set, way, nu);
  return 0;
}

static void pol_run(cs_cache *c, const uint64_t *lines, const uint64_t *next,
                    uint64_t base, size_t n) {
  uint64_t hits = 0;
  (void)next;
  (void)base;
  for (size_t k = 0; k < n; k++) {
#ifdef OCTRACE_POLICY_NEXT_USE
    hits += (uint64_t)pol_one(c, lines[k], next[k]);
#else
    hits += (uint64_t)pol_one(c, lines[k], 0);
#endif
  }
  c->hits += hits;
  c->misses += n - hits;
  c->clock += n;
}

/* One access outside a stream (the shared L2's replay, run.c): no next-use
** information, so policies that need it may not use this. */
static int pol_access(cs_cache *c, uint64_t line) {
  int hit = pol_one(c, line, UINT64_MAX);
  c->hits += (uint64_t)hit;
  c->misses += (uint64_t)!hit;
  c->clock++;
  return hit;
}
