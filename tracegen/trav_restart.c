/*
** trav_restart.c: the `restart` and `shortstack:N` traversals, in every
** precision.
**
** Both are `ordered` as a stackless or short-stack unit would read it
** (tracegen.md, "Traversals and their reads"): the same hit and the same
** visits in the same order, but a unit that keeps only the descriptor
** states of its N deepest ancestors (restart: N = 0) must re-read the path
** from the root when `ordered` backtracks to an ancestor whose state it has
** dropped.  So each function here runs the precision's ordered traversal
** and then rewrites its read list in place.
**
** The model.  Let k be the depth of the current node and h the number of
** states held; the held states are always those of depths k-h .. k-1 (a
** run ending at the parent), because states are pushed at the top, dropped
** at the bottom and popped from the top.  Ordered's next visit is a node c
** of depth d whose parent A (depth a = d - 1) is the current node or one
** of its ancestors (ordered reads in preorder):
**
**   descent    a = k: push the current node's state, h = min(h + 1, N);
**              read c.
**   held       a < k and a >= k - h: pop the states deeper than a,
**              h = a - (k - h) + 1; read c.
**   restart    a < k - h: read the path root .. A again (d reads), after
**              which the unit holds the N deepest of those d states,
**              h = min(N, d); read c.
**
** With N >= D - 1 nothing is ever dropped and the reads are ordered's.
**
** The rewrite, in place in O(output) time and no memory beyond the
** output:
**   1. Forward over the visits: run the model, mark each visit that
**      restarts (RESTART_MARK in its code) and count the output length L.
**   2. Make room for L codes (a fixed caller buffer keeps only its first
**      cap reads, and the result is TG_E_LIMIT).
**   3. Backward over the visits: write each visit's reads at the end of
**      the room still free: its path root .. parent and then itself when
**      marked (an ancestor of c at depth q is c >> 3(d - q)), itself
**      otherwise.  A visit's output starts at or after its own position,
**      so no visit is overwritten before it is read.
*/
#include <assert.h>
#include <stdlib.h>

#include "tg_internal.h"

/* Set on a visit's code in step 1 when the unit restarts for it.  Codes
** of internal nodes have depth <= 20 and so are < 2^61: bit 63 is free. */
#define RESTART_MARK (1ull << 63)

typedef tg_status (*ordered_fn)(const tg_svo *, const tg_ray *, tg_reads *, tg_hit *);

static unsigned code_depth(uint64_t code) { return (unsigned)(63 - __builtin_clzll(code)) / 3; }

/* Rewrite ordered's visits rd->c[0 .. rd->n) into the reads of a unit
** with N stack entries (see the essay).  `full` is 1 when the visits are
** complete, 0 when ordered stopped at a fixed buffer's end.  Sets *extra to
** the reads added (re-reads). */
static tg_status stack_reads(tg_reads *rd, unsigned N, int full, size_t *extra) {
  const size_t n = rd->n;
  *extra = 0;
  if (n == 0) return full ? TG_OK : TG_E_LIMIT;
#ifndef NDEBUG
  uint64_t path[FMT_MORTON_MAX_DEPTH + 1];   /* path[q]: current node's ancestor at depth q */
  path[0] = rd->c[0];
#endif
  assert(rd->c[0] == 1);

  /* 1. */
  unsigned k = 0, h = 0;                      /* current depth, states held */
  size_t L = 1;
  for (size_t i = 1; i < n; i++) {
    const uint64_t c = rd->c[i];
    const unsigned d = code_depth(c), a = d - 1;
    assert(d >= 1 && a <= k && path[a] == c >> 3);
    if (a == k) {
      h = h < N ? h + 1 : N;
    } else if (a + h >= k) {
      h = a + h + 1 - k;
    } else {
      rd->c[i] = c | RESTART_MARK;
      L += d;
      h = d < N ? d : N;
    }
    k = d;
    L++;
#ifndef NDEBUG
    path[d] = c;
#endif
  }
  *extra = L - n;

  /* 2. */
  size_t limit = L;
  tg_status st = full ? TG_OK : TG_E_LIMIT;
  if (L > rd->cap) {
    if (rd->fixed) {
      limit = rd->cap;
      st = TG_E_LIMIT;
    } else {
      uint64_t *p = realloc(rd->c, L * sizeof *p);
      if (!p) {
        for (size_t i = 0; i < n; i++) rd->c[i] &= ~RESTART_MARK;
        return TG_E_NOMEM;
      }
      rd->c = p;
      rd->cap = L;
    }
  }

  /* 3. */
  size_t j = L;
  for (size_t i = n; i-- > 0;) {
    const uint64_t v = rd->c[i], c = v & ~RESTART_MARK;
    const unsigned d = (v & RESTART_MARK) ? code_depth(c) : 0;
    j -= d + 1;
    assert(j >= i);
    for (unsigned q = 0; q <= d; q++)
      if (j + q < limit) rd->c[j + q] = c >> (3 * (d - q));
  }
  assert(j == 0);
  rd->n = limit;
  return st;
}

/* Run ordered, then rewrite its reads for a stack of N entries. */
static tg_status restart(ordered_fn ordered, const tg_svo *s, const tg_ray *r, unsigned N, tg_reads *rd,
                         tg_hit *hit) {
  tg_status st = ordered(s, r, rd, hit);
  if (st != TG_OK && st != TG_E_LIMIT) return st;
  size_t extra;
  tg_status rs = stack_reads(rd, N, st == TG_OK, &extra);
  hit->steps += (uint32_t)extra;
  return rs;
}

tg_status tg_trav_restart_double(const tg_svo *s, const tg_ray *r, unsigned stack, tg_reads *rd, tg_hit *hit) {
  return restart(tg_trav_ordered_double, s, r, stack, rd, hit);
}
tg_status tg_trav_restart_float(const tg_svo *s, const tg_ray *r, unsigned stack, tg_reads *rd, tg_hit *hit) {
  return restart(tg_trav_ordered_float, s, r, stack, rd, hit);
}
tg_status tg_trav_restart_fixed(const tg_svo *s, const tg_ray *r, unsigned stack, tg_reads *rd, tg_hit *hit) {
  return restart(tg_trav_ordered_fixed, s, r, stack, rd, hit);
}
tg_status tg_trav_restart_exact(const tg_svo *s, const tg_ray *r, unsigned stack, tg_reads *rd, tg_hit *hit) {
  return restart(tg_trav_ordered_exact, s, r, stack, rd, hit);
}
