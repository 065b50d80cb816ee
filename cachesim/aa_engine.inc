/*
** aa_engine.inc: the all-associativity engine's access, written once for
** each width of stored key.  Included by curve.c (part 2), which first
** defines
**
**   AA_KEY    the type of a stack entry: uint32_t when every line is below
**             2^32 - 1 (half the memory, and half the bytes that searches
**             and shifts move), else uint64_t;
**   AA_(x)    this width's name for helper x.
**
** An entry holds ~line narrowed to AA_KEY, so 0 means empty.
*/

/* The stack of line's set at level l, and (rings) its head. */
static inline AA_KEY *AA_(set)(const aa_level *l, uint64_t line, unsigned *h) {
  uint64_t k = line & l->mask;
  *h = l->head ? l->head[k] : 0;
  return (AA_KEY *)l->tag + k * l->W;
}

/* st[1..n] = st[0..n-1].  Short moves, the common ones, are a loop: a
** library call costs more than moving a few entries, and it sits on the
** chain through memory that links consecutive accesses to one set (the
** empty asm keeps the compiler from making the loop a memmove call again).
** Longer ones are memmove's.  The bound is CS_AA_SHORT_MOVE (curve.c). */
static inline void AA_(up)(AA_KEY *st, size_t n) {
  if (n > CS_AA_SHORT_MOVE) {
    memmove(st + 1, st, n * sizeof *st);
    return;
  }
  for (size_t q = n; q > 0; q--) {
    AA_KEY v = st[q - 1];
    __asm__("" : "+r"(v));
    st[q] = v;
  }
}

/* Put key at the front of a stack whose line is absent, dropping the
** oldest entry of a full one. */
static inline void AA_(push)(const aa_level *l, uint64_t line, AA_KEY *st, unsigned h,
                             AA_KEY key) {
  if (l->head) {
    h = h ? h - 1 : l->W - 1;
    st[h] = key;
    l->head[line & l->mask] = (uint8_t)h;
  } else {
    AA_(up)(st, l->W - 1);
    st[0] = key;
  }
}

/* The position of key in a ring of W entries with head h, searching from
** position `from` on; W when absent (an empty entry ends the search: the
** empties are the oldest).  The ring is walked as its two straight runs.
** A plain array is this ring with h = 0; the access loop searches and
** shifts those inline (merging them here measured about 2% slower on the
** benchmark batch, the fine set counts being plain and hot). */
static inline unsigned AA_(ring_find)(const AA_KEY *st, unsigned h, unsigned from, unsigned W,
                                      AA_KEY key) {
  unsigned j = h + from >= W ? h + from - W : h + from, q = from, left = W - from;
  while (left) {
    unsigned run = W - j < left ? W - j : left;
    for (unsigned e = j + run; j < e; j++, q++) {
      AA_KEY v = st[j];
      if (v == key) return q;
      if (v == 0) return W;
    }
    left -= run;
    j = 0;
  }
  return W;
}

/* Shift positions 0..p-1 of a ring with head h one place older (to
** 1..p), over the entry at position p, as straight runs. */
static inline void AA_(ring_shift)(AA_KEY *st, unsigned h, unsigned p, unsigned W) {
  unsigned j = h + p;
  if (j >= W) {                  /* the run wraps: its part at 0.. first */
    AA_(up)(st, j - W);
    st[0] = st[W - 1];
    j = W - 1;
  }
  AA_(up)(st + h, j - h);
}

/* One access; `first` is 1 when the line is known never to have been
** accessed.  Three facts cut the work.  A line never accessed before is
** absent from every stack: nothing to search (the deepest octree levels
** are mostly such first reads; a first access the filter cannot tell
** apart is searched for, and not found, which gives the same counts).
** And two facts about the stacks of 2^s and 2^(s+1) sets (low index).
** Inclusion: the line's set at 2^(s+1) sets holds a subset of the lines of
** its set at 2^s, in the same recency order, so the line's position there
** is at most its position at 2^s.
** And so, if the line is the most recent of its set at 2^s sets (position
** 0), it is at position 0 at every finer set count too, where an access
** changes nothing.  Most accesses of an octree depth are such repeats at
** all but the coarsest few set counts.
**   0. A first access: count it in cold and put the line at the front of
**      its set at every set count.
**   1. Find the coarsest simulated set count at which the line is the most
**      recent of its set (a scan of L from the coarse end, where the
**      stacks are small and cached; the property holds for a suffix of
**      L).  There, and at every finer set count, the access is a hit at
**      position 0 and changes nothing.
**   2. For each coarser one, from the finest to the coarsest, the line is
**      not at position 0: search its set's stack from position `from`
**      (>= 1; nothing before it can be the line), stopping at an empty
**      entry or the end.  Position 1 is tried first, and a find there is
**      a swap with the head: at the coarsest set counts it is the most
**      common hit (a line read again after one other line of its set).
**   3. Absent: count a miss, put the line at the front; the coarser sets
**      are searched from this stack's depth on (and not at all once that
**      depth reaches their own).
**   4. Found at p: count it, move the line to the front, shifting the p
**      entries before it one place older; search the coarser sets from p. */
static inline void AA_(access)(cs_aa *a, uint64_t line, int first) {
  const AA_KEY key = (AA_KEY)~line;
  assert(key != 0 && line <= a->max_line);
  unsigned h;
  if (first) {                                                         /* 0 */
    a->cold++;
    for (unsigned i = 0; i < a->nsim; i++) {
      const aa_level *l = &a->L[i];
      AA_KEY *st = AA_(set)(l, line, &h);
      AA_(push)(l, line, st, h, key);
    }
    return;
  }
  unsigned lo = 0;                                                     /* 1 */
  for (; lo < a->nsim; lo++) {
    const AA_KEY *st = AA_(set)(&a->L[lo], line, &h);
    if (st[h] == key) break;
  }
  unsigned from = 1;
  for (unsigned i = lo; i-- > 0;) {
    const aa_level *l = &a->L[i];
    const unsigned W = l->W;
    AA_KEY *st = AA_(set)(l, line, &h);
    unsigned p = W;
    if (from == 1 && W > 1) {                                          /* 2 */
      const unsigned j = h + 1 == W ? 0 : h + 1;
      if (st[j] == key) {               /* position 1: swap with the head */
        l->hist[1]++;
        st[j] = st[h];
        st[h] = key;
        continue;
      }
    }
    if (from < W) {
      if (!l->head) {           /* ring_find with h = 0, without its runs */
        for (unsigned q = from; q < W; q++) {
          AA_KEY v = st[q];
          if (v == key) { p = q; break; }
          if (v == 0) break;
        }
      } else {
        p = AA_(ring_find)(st, h, from, W, key);
      }
    }
    if (p == W) {                                                      /* 3 */
      l->hist[a->ways]++;
      AA_(push)(l, line, st, h, key);
      if (W > from) from = W;
      continue;
    }
    l->hist[p]++;                                                      /* 4 */
    if (!l->head) {
      AA_(up)(st, p);
    } else {
      AA_(ring_shift)(st, h, p, W);
    }
    st[h] = key;
    from = p;
  }
}
