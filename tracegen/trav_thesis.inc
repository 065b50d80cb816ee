/*
** trav_thesis.inc: the `thesis` traversal (the thesis's Algorithm 2),
** written once for every precision.
**
** trav_ordered.c (double, float, fixed) and trav_exact.c (exact) include
** this file right after trav_ordered.inc, under the same precision macros:
** T, TCTX_FIELDS, TSETUP, TTEARDOWN, TMOVING, TINSIDE, TPLANE, TCMP,
** TZERO, TNEGINF, TPOSINF, TDBL and the optional TSCALAR, whose meanings
** trav_ordered.inc's header gives; TNAME and TN are redefined for this
** template (e.g. tg_trav_thesis_double, hd_x) before the include.
**
** Reads (tracegen.md, "Traversals and their reads").  A stack-based depth
** first walk with no early exit: pop a node, read its descriptor, and for
** each child in octant order 0..7 that is non-empty and whose closed box
** the ray (t >= 0) meets, a leaf child is a hit candidate and an internal
** child is pushed.  Pops are LIFO, so a node's children are read in
** descending octant order, each subtree completely before the next.  The
** recursion below is that stack: a node's pushed children are kept in its
** frame and walked last pushed first, which gives the same read order.
** Every non-empty internal node whose closed box the ray meets is read
** exactly once (a child's box lies in its parent's, so the ray meets every
** ancestor of a node it meets).
**
** Geometry and hit.  The plane times are the ones `ordered` computes: a
** mid plane's time is computed once at its node and shared by the boxes it
** bounds, entry = max(0, slab entries), a box is met when entry <= exit.
** Every candidate leaf is compared, and the best is the least (entry,
** code), so the hit is `ordered`'s in the same precision.
**
** Steps:
**   walk(node)
**     1. Read the node's descriptor.
**     2. Compute the mid-plane time of every moving axis, and per axis the
**        interval [E, X] of each half of the node.
**     3. For each non-empty child, octant 0..7: entry = max(0, E of its
**        halves), exit = min(X of its halves); skip it unless entry <=
**        exit; a leaf child replaces the best hit when (entry, code) is
**        less; an internal child is pushed.
**     4. Pop the pushed children, the last pushed first, and walk each.
*/

#ifdef TSCALAR
#define HLT(c, x, y) ((x) < (y))
#define HGT(c, x, y) ((x) > (y))
#define HEQ(c, x, y) ((x) == (y))
#else
#define HLT(c, x, y) (TCMP(c, x, y) < 0)
#define HGT(c, x, y) (TCMP(c, x, y) > 0)
#define HEQ(c, x, y) (TCMP(c, x, y) == 0)
#endif

typedef struct TN(ctx) {
  const tg_svo *s;
  unsigned D;
  const tg_ray *r;        /* the index-space ray, as given */
  int moving[3];          /* TMOVING per axis */
  tg_reads *rd;           /* the reads, in order */
  int err;                /* TG_E_* once a read could not be stored */
  uint32_t steps;         /* nodes walked */
  T best_t;               /* entry of the best candidate, +inf when none */
  uint64_t best;          /* its code, UINT64_MAX when none */
  uint8_t best_face;      /* its entered face (tg_hit.face) */
  TCTX_FIELDS
} TN(ctx);

/* A box's plane times per moving axis: lo[a] at its lower plane, hi[a] at
** its upper one (unused on parallel axes). */
typedef struct TN(box) {
  T lo[3], hi[3];
} TN(box);

/* Append one read; grows rd unless it is the caller's fixed buffer. */
static int TN(read)(TN(ctx) *c, uint64_t code) {
  tg_reads *rd = c->rd;
  if (rd->n == rd->cap) {
    if (rd->fixed) { c->err = TG_E_LIMIT; return 0; }
    size_t cap = rd->cap ? rd->cap * 2 : 256;
    uint64_t *p = realloc(rd->c, cap * sizeof *p);
    if (!p) { c->err = TG_E_NOMEM; return 0; }
    rd->c = p;
    rd->cap = cap;
  }
  rd->c[rd->n++] = code;
  return 1;
}

/* The face through which the ray enters box b at time `entry`: the lowest
** moving axis whose slab entry is that time, 2 * axis + 1 when it is the
** upper plane; 0xFF when entry is 0 (the ray starts in or on the box). */
static uint8_t TN(face)(TN(ctx) *c, const TN(box) *b, T entry) {
  for (int a = 0; a < 3; a++) {
    if (!c->moving[a]) continue;
    int up = c->r->d[a] < 0;
    T e = up ? b->hi[a] : b->lo[a];
    if (HEQ(c, e, entry) && HGT(c, e, TZERO)) return (uint8_t)(2 * a + up);
  }
  return 0xFF;
}

static void TN(walk)(TN(ctx) *c, unsigned depth, size_t idx, uint64_t code, const double lo[3],
                     double size, const TN(box) *b) {
  const tg_svo *s = c->s;
  c->steps++;
  /* 1. */
  if (!TN(read)(c, code)) return;
  const unsigned mask = s->mask[depth][idx];

  /* 2.  Half h of axis a spans [E[a][h], X[a][h]] in time. */
  const double half = size * 0.5;
  double mid[3];
  T tm[3], E[3][2], X[3][2];
  for (int a = 0; a < 3; a++) {
    mid[a] = lo[a] + half;
    tm[a] = TZERO;
    if (!c->moving[a]) {
      for (int h = 0; h < 2; h++) {
        int in = h ? TINSIDE(c, a, mid[a], lo[a] + size) : TINSIDE(c, a, lo[a], mid[a]);
        E[a][h] = in ? TNEGINF : TPOSINF;
        X[a][h] = in ? TPOSINF : TNEGINF;
      }
      continue;
    }
    tm[a] = TPLANE(c, mid[a], a);
    int fwd = c->r->d[a] > 0;
    E[a][0] = fwd ? b->lo[a] : tm[a];
    X[a][0] = fwd ? tm[a] : b->lo[a];
    E[a][1] = fwd ? tm[a] : b->hi[a];
    X[a][1] = fwd ? b->hi[a] : tm[a];
  }

  /* 3. */
  const unsigned cd = depth + 1;
  unsigned pushed[8];
  int np = 0;
  for (unsigned oct = 0; oct < 8; oct++) {
    if (!(mask >> oct & 1)) continue;
    T en = TZERO, ex = TPOSINF;
    for (int a = 0; a < 3; a++) {
      unsigned h = oct >> a & 1;
      if (HGT(c, E[a][h], en)) en = E[a][h];
      if (HLT(c, X[a][h], ex)) ex = X[a][h];
    }
    if (HGT(c, en, ex)) continue;
    uint64_t child = code << 3 | oct;
    if (cd < c->D) {
      pushed[np++] = oct;
      continue;
    }
    if (HLT(c, en, c->best_t) || (HEQ(c, en, c->best_t) && child < c->best)) {
      TN(box) cb;
      for (int a = 0; a < 3; a++) {
        unsigned h = oct >> a & 1;
        cb.lo[a] = h ? tm[a] : b->lo[a];
        cb.hi[a] = h ? b->hi[a] : tm[a];
      }
      c->best_t = en;
      c->best = child;
      c->best_face = TN(face)(c, &cb, en);
    }
  }

  /* 4. */
  while (np > 0) {
    unsigned oct = pushed[--np];
    TN(box) cb;
    double clo[3];
    for (int a = 0; a < 3; a++) {
      unsigned h = oct >> a & 1;
      cb.lo[a] = h ? tm[a] : b->lo[a];
      cb.hi[a] = h ? b->hi[a] : tm[a];
      clo[a] = h ? mid[a] : lo[a];
    }
    size_t cidx = s->first[depth][idx] + tg_rank8(mask, oct);
    TN(walk)(c, cd, cidx, code << 3 | oct, clo, half, &cb);
    if (c->err) return;
  }
}

/* Cast: set up the ray, test the root cube, walk from the root, fill the
** hit. */
tg_status TNAME(const tg_svo *s, const tg_ray *r, tg_reads *rd, tg_hit *hit) {
  TN(ctx) c;
  memset(&c, 0, sizeof c);
  c.s = s;
  c.D = s->depth;
  c.r = r;
  c.rd = rd;
  c.best_t = TPOSINF;
  c.best = UINT64_MAX;
  c.best_face = 0xFF;
  rd->n = 0;
  int st = TSETUP(&c, r);
  if (st) return (tg_status)st;
  const double size = (double)(1ull << s->depth), lo[3] = {0, 0, 0};
  TN(box) b;
  T en = TZERO, ex = TPOSINF;
  int meets = s->count[0] != 0;
  for (int a = 0; a < 3; a++) {
    c.moving[a] = TMOVING(&c, a);
    b.lo[a] = b.hi[a] = TZERO;
    if (!c.moving[a]) {
      if (!TINSIDE(&c, a, 0.0, size)) meets = 0;
      continue;
    }
    b.lo[a] = TPLANE(&c, 0.0, a);
    b.hi[a] = TPLANE(&c, size, a);
    int fwd = r->d[a] > 0;
    T e = fwd ? b.lo[a] : b.hi[a], x = fwd ? b.hi[a] : b.lo[a];
    if (HGT(&c, e, en)) en = e;
    if (HLT(&c, x, ex)) ex = x;
  }
  if (meets && !HGT(&c, en, ex)) TN(walk)(&c, 0, 0, 1, lo, size, &b);
  hit->steps = c.steps;
  st = c.err;
  if (!st && c.best != UINT64_MAX) {
    hit->hit = 1;
    hit->t = TDBL(&c, c.best_t);
    hit->voxel = c.best;
    fmt_morton_decode(c.best, &hit->x, &hit->y, &hit->z);
    hit->face = c.best_face;
  } else if (!st) {
    hit->hit = 0;
    hit->t = INFINITY;
    hit->voxel = 0;
    hit->x = hit->y = hit->z = 0xFFFFFFFFu;
    hit->face = 0xFF;
  }
  TTEARDOWN(&c);
  return (tg_status)st;
}

#undef HLT
#undef HGT
#undef HEQ
