/*
** list.h: a recency list per set, shared by the LRU-family policies (lru,
** lip, bip).
**
** Each way carries {prev, next} way numbers (line_state, 8 bytes) and each
** set {head, tail} (set_state, 8 bytes): head is the most recently used
** way, tail the least.  Every operation is O(1), whatever the
** associativity, so a fully associative cache of 2^18 lines costs what a
** 2-way one does.  CS_LIST_NIL ends the list.
*/
#ifndef OCTRACE_POLICY_LIST_H
#define OCTRACE_POLICY_LIST_H

#include "cs_internal.h"

#define CS_LIST_NIL UINT32_MAX

typedef struct cs_link { uint32_t prev, next; } cs_link;  /* per way */
typedef struct cs_ends { uint32_t head, tail; } cs_ends;  /* per set */

static inline cs_link *cs_list_links(cs_cache *c, uint64_t set) {
  return (cs_link *)(void *)c->line_state + set * c->ways;
}
static inline cs_ends *cs_list_ends(cs_cache *c, uint64_t set) {
  return (cs_ends *)(void *)c->set_state + set;
}

/* Make every set's list empty (called at reset). */
static inline void cs_list_reset(cs_cache *c) {
  for (uint64_t s = 0; s < c->sets; s++) {
    cs_ends *e = cs_list_ends(c, s);
    e->head = e->tail = CS_LIST_NIL;
  }
}

static inline void cs_list_unlink(cs_link *l, cs_ends *e, uint32_t w) {
  uint32_t p = l[w].prev, n = l[w].next;
  if (p != CS_LIST_NIL) l[p].next = n; else e->head = n;
  if (n != CS_LIST_NIL) l[n].prev = p; else e->tail = p;
}
static inline void cs_list_push_head(cs_link *l, cs_ends *e, uint32_t w) {
  l[w].prev = CS_LIST_NIL;
  l[w].next = e->head;
  if (e->head != CS_LIST_NIL) l[e->head].prev = w; else e->tail = w;
  e->head = w;
}
static inline void cs_list_push_tail(cs_link *l, cs_ends *e, uint32_t w) {
  l[w].next = CS_LIST_NIL;
  l[w].prev = e->tail;
  if (e->tail != CS_LIST_NIL) l[e->tail].next = w; else e->head = w;
  e->tail = w;
}
/* Move a linked way to the head. */
static inline void cs_list_touch(cs_cache *c, uint64_t set, uint64_t way) {
  cs_ends *e = cs_list_ends(c, set);
  if (e->head == (uint32_t)way) return;
  cs_link *l = cs_list_links(c, set);
  cs_list_unlink(l, e, (uint32_t)way);
  cs_list_push_head(l, e, (uint32_t)way);
}
/* Unlink and return the tail (the set is full, so it is not empty). */
static inline uint64_t cs_list_pop_tail(cs_cache *c, uint64_t set) {
  cs_ends *e = cs_list_ends(c, set);
  uint32_t w = e->tail;
  assert(w != CS_LIST_NIL);
  cs_list_unlink(cs_list_links(c, set), e, w);
  return w;
}

#endif /* OCTRACE_POLICY_LIST_H */
