/*
** lru.c: least recently used.
**
** Two representations, chosen by the geometry when the cache is made and
** kept for its whole life (reset, run and access all dispatch on c->ways):
**
**   - a set of at most LRU_ORDERED_WAYS ways keeps its recency order packed
**     in one 32-bit word (the first 4 bytes of its set_state), a nibble per
**     position: nibble 0 is the way used last, nibble W-1 the victim.
**     Lines never move between ways.  An access first checks the way of
**     nibble 0 (octree reads come back to what was just read, and then
**     nothing changes), else compares the line with all W tags, which the
**     way count being a constant turns into straight-line code; the way's
**     position in the order is found with the zero-nibble test, and the
**     nibbles in front of it move up by one.  One 4-byte store per access
**     that is not a repeat, plus the tag on a miss.  An empty set's order
**     is W-1, ..., 1, 0 from the front, so its tail is way 0 and misses
**     fill the ways in way order before anything is evicted;
**   - larger sets go through the engine (engine.inc) with a recency list
**     per set (list.h): a hit or a fill moves the way to the head and the
**     victim is the tail.  O(1) per access at any associativity.
**
** Both give the same hits and misses (the tests run every geometry against
** the reference).  LRU is a stack algorithm, so the one-pass curves
** (curve.c) give its misses at every size at once (CS_POL_LRU_STACK).
*/
#include <assert.h>

#include "list.h"

/* Largest way count whose order is a packed word.  Default 8, the most
** nibbles a 32-bit word holds.  On the benchmark trace (bunny, depth 10,
** 8-way sets) the packed form took 3.2 ns an access against 5.2 for the
** list, whose pointer updates and guess-then-scan cost more than a few
** compares; past 8 ways the list is kept for its O(1) update. */
#define LRU_ORDERED_WAYS 8

static inline uint32_t *lru_order(cs_cache *c, uint64_t set) {
  return (uint32_t *)(void *)(c->set_state + set * sizeof(cs_ends));
}
static uint32_t lru_order_empty(unsigned W) {
  uint32_t o = 0;
  for (unsigned i = 0; i < W; i++) o |= (uint32_t)(W - 1 - i) << (4 * i);
  return o;
}
#ifndef NDEBUG
/* Invariant: an order of W ways holds each of 0..W-1 once, and zeros above. */
static int lru_order_ok(uint32_t o, unsigned W) {
  unsigned seen = 0;
  for (unsigned i = 0; i < W; i++) seen |= 1u << ((o >> (4 * i)) & 15);
  return seen == (1u << W) - 1 && (W == 8 || o >> (4 * W) == 0);
}
#endif

static void pol_reset(cs_cache *c) {
  if (c->ways > LRU_ORDERED_WAYS) {
    cs_list_reset(c);
    return;
  }
  uint32_t o = lru_order_empty((unsigned)c->ways);
  for (uint64_t s = 0; s < c->sets; s++) *lru_order(c, s) = o;
}

static inline void pol_hit(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  cs_list_touch(c, set, way);
}
static inline uint64_t pol_victim(cs_cache *c, uint64_t set) {
  return cs_list_pop_tail(c, set);
}
static inline void pol_fill(cs_cache *c, uint64_t set, uint64_t way, uint64_t nu) {
  (void)nu;
  cs_list_push_head(cs_list_links(c, set), cs_list_ends(c, set), (uint32_t)way);
}

/* The engine's loop, under other names: pol_run and pol_access below pick
** it or the packed order. */
#define pol_run engine_run
#define pol_access engine_access
#define OCTRACE_POLICY_HOOKS
#include "engine.inc"
#undef pol_run
#undef pol_access

/* One access to a set of W <= LRU_ORDERED_WAYS ways; returns 1 on a hit.
**   1. the way used last holds the line: a hit, and the order stays;
**   2. else compare the line with the set's W tags;
**   3. on a hit, the way is the match, and its position the lowest nibble
**      of the order equal to it (the zero-nibble test: a borrow starts
**      only at a zero nibble, so the lowest flag is exact); on a miss the
**      way is the tail (position W - 1), and the line goes in;
**   4. move the way to the front: the nibbles before its position shift up
**      by one, the ones after stay. */
static inline __attribute__((always_inline)) int lru_ordered(cs_cache *c, uint64_t line,
                                                             const unsigned W) {
  uint64_t set = cs_cache_set(c, line);
  uint64_t *t = c->tag + set * W;
  uint32_t *op = lru_order(c, set), o = *op;
  assert(lru_order_ok(o, W));
  if (t[o & 15] == line) return 1;                           /* 1 */
  unsigned m = 0;                                            /* 2 */
#pragma GCC unroll 8
  for (unsigned i = 0; i < W; i++) m |= (unsigned)(t[i] == line) << i;
  unsigned hit = m != 0, way, pos;
  if (hit) {                                                 /* 3 */
    way = (unsigned)__builtin_ctz(m);
    uint32_t x = o ^ (way * 0x11111111u);
    pos = (unsigned)__builtin_ctz((x - 0x11111111u) & ~x & 0x88888888u) >> 2;
  } else {
    pos = W - 1;
    way = (o >> (4 * pos)) & 15;
    t[way] = line;
  }
  uint32_t low = (1u << (4 * pos)) - 1, at = 15u << (4 * pos);  /* 4 */
  *op = (o & ~(low | at)) | ((o & low) << 4) | way;
  return (int)hit;
}

static inline __attribute__((always_inline)) uint64_t lru_ordered_n(cs_cache *c,
                                                                    const uint64_t *lines,
                                                                    size_t n, const unsigned W) {
  uint64_t hits = 0;
  for (size_t k = 0; k < n; k++) hits += (uint64_t)lru_ordered(c, lines[k], W);
  return hits;
}

/* Replay: the packed order's instance for the way count, or the engine. */
static void pol_run(cs_cache *c, const uint64_t *lines, const uint64_t *next, uint64_t base,
                    size_t n) {
  uint64_t hits;
  switch (c->ways) {
  case 1: hits = lru_ordered_n(c, lines, n, 1); break;
  case 2: hits = lru_ordered_n(c, lines, n, 2); break;
  case 3: hits = lru_ordered_n(c, lines, n, 3); break;
  case 4: hits = lru_ordered_n(c, lines, n, 4); break;
  case 5: hits = lru_ordered_n(c, lines, n, 5); break;
  case 6: hits = lru_ordered_n(c, lines, n, 6); break;
  case 7: hits = lru_ordered_n(c, lines, n, 7); break;
  case 8: hits = lru_ordered_n(c, lines, n, 8); break;
  default: engine_run(c, lines, next, base, n); return;
  }
  _Static_assert(LRU_ORDERED_WAYS == 8, "the cases above go up to 8");
  c->hits += hits;
  c->misses += n - hits;
  c->clock += n;
}

/* One access (the L2 replay), by the same choice. */
static int pol_access(cs_cache *c, uint64_t line) {
  if (c->ways > LRU_ORDERED_WAYS) return engine_access(c, line);
  uint64_t before = c->hits;
  pol_run(c, &line, NULL, 0, 1);
  return c->hits != before;
}

const cs_policy_ops cs_policy_lru = {
  "lru", "least recently used: evict the line unused for longest",
  CS_POL_FILLS_FIRST | CS_POL_LRU_STACK,
  sizeof(cs_link), sizeof(cs_ends), 0, pol_reset, pol_run, pol_access,
};
