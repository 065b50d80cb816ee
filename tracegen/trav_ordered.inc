/*
** trav_ordered.inc: the `ordered` traversal, written once for every
** precision.  Included by trav_ordered.c (double, float, fixed) and
** trav_exact.c (exact rationals), each of which first defines:
**
**   T                  the type of a plane time
**   TNAME              the function to define, e.g. tg_trav_ordered_double
**   TN(x)              a name for this instantiation's helper x
**   TCTX_FIELDS        extra fields of the per-ray context (the ray in the
**                      precision's own form)
**   TSETUP(c, r)       fill those fields from the index-space ray r; 0 on
**                      success, or a tg_status
**   TTEARDOWN(c)       release them
**   TMOVING(c, a)      the ray moves along axis a (else it is parallel)
**   TINSIDE(c, a, p0, p1)  parallel axis: p0 <= o[a] <= p1
**   TPLANE(c, p, a)    the time at which the ray crosses plane p (an
**                      integer-valued double) of axis a
**   TCMP(c, x, y)      <0, 0, >0 as time x is before, at, after time y
**   TSCALAR            (optional) defined when T is a plain arithmetic type:
**                      comparisons then use < > == directly, which the
**                      compiler turns into single compares (a three-way
**                      TCMP result tested against 0 was measured to cost
**                      a third of the double traversal's time)
**   TZERO, TNEGINF, TPOSINF   the times 0, -infinity, +infinity
**   TDBL(c, x)         a time as a double, for tg_hit.t
**
** The algorithm is the one trav_ordered.c's header describes: a plane's
** time is computed once, where the plane is a node's mid plane (or for the
** root's planes), and shared by every box that the plane bounds, so boxes
** that share a plane agree on when the ray crosses it; whether two plane
** times compare equal, less or greater is the precision's business.
**
** Steps:
**   visit(node)
**     1. Read the node's descriptor.
**     2. Compute the mid-plane time of every moving axis, and per axis the
**        interval [E, X] of each half of the node.
**     3. For each non-empty child: entry = max(0, E of its halves), exit =
**        min(X of its halves); keep it if entry <= exit.
**     4. Sort the kept children by (entry, octant).
**     5. In that order: stop at the first child that cannot beat the best
**        hit; a voxel child becomes the best hit, an internal one is
**        visited.
**
** How the code does it.  The recursion is an explicit stack of frames,
** one per depth (TN(frame)), and steps 3 and 4 usually take a shortcut
** that gives the same children in the same order with the same entry and
** exit bits: the ray passes through the children in sequence, one mid
** plane crossing at a time, so when no two times tie (the condition is in
** enter()'s header) the sorted crossings list the children met without
** testing all eight; with a tie the code does steps 3 and 4 as written.
** Slab times are kept in ray order (entered, mid plane, left) and a
** child's are found by indexing with its octant, not by selecting.
** Together these made the double traversal about 10% faster on the bunny
** benchmark; the same rays go through every precision unchanged (the
** shortcut only compares times, as steps 3 and 4 would).
**
** Three more shortcuts, none of which changes a read or a hit:
**   - visit() and enter() are inlined and compiled twice, once for a ray
**     that moves on every axis (the parallel-axis tests drop out) and once
**     for any ray;
**   - where one comparison of two times has already ruled out "less",
**     "equal" is tested as "not greater", one compare instead of two;
**   - a hit ends the visit at once when no node on the ray took the list
**     (see visit()), instead of popping every frame to find that no
**     candidate left can beat it.
** With them the bunny benchmark went from about 14.0 to 16.2 Mrays/s
** (results/bench/README.md, ninth session).  And two per ray (tenth
** session, 16.1-16.2 -> 16.8-16.9): the context is set field by field,
** not by a memset call, and the hit's coordinates are taken from its
** frame's box corners, not decoded from its Morton code.
*/

#ifdef TSCALAR
#define TLT(c, x, y) ((x) < (y))
#define TGT(c, x, y) ((x) > (y))
#define TEQ(c, x, y) ((x) == (y))
#else
#define TLT(c, x, y) (TCMP(c, x, y) < 0)
#define TGT(c, x, y) (TCMP(c, x, y) > 0)
#define TEQ(c, x, y) (TCMP(c, x, y) == 0)
#endif

typedef struct TN(ctx) {
  const tg_svo *s;
  unsigned D;
  const tg_ray *r;        /* the index-space ray, as given */
  int moving[3];          /* TMOVING per axis */
  unsigned neg[3];        /* 1 when d[a] < 0: the ray crosses the upper
                             half of a node first */
  tg_reads *rd;
  int err;                /* TG_E_* once a read could not be stored */
  uint32_t steps;
  int listed;             /* some node took the list (a tie): a hit does
                             not end the traversal at once */
  T best_t;               /* entry of the best hit so far, +inf when none */
  uint64_t best;          /* its code, UINT64_MAX when none */
  uint8_t best_face;
  uint32_t best_xyz[3];   /* its index coordinates */
  TCTX_FIELDS
} TN(ctx);

/* One node on the path from the root to the node being visited: the
** recursion of visit() kept as an explicit stack, frame k for depth k.
** Per axis a, lm[a] = {lo, mid} of the node's box, and on a moving axis
** ts[a] = {tin, tm, tout}: the ray is inside the node's slab over
** [tin, tout], in the half it crosses first (the lower one when d > 0)
** over [tin, tm] and in the other over [tm, tout], so a child's slab is
** ts[a][k], ts[a][k + 1] with k = 0 for the first half, 1 for the other
** (indexing, not selecting, keeps the choice off the branch predictor).
** On a parallel axis ts holds zeros, never read. */
typedef struct TN(frame) {
  uint64_t code;          /* the node */
  size_t idx;             /* its index among the nodes of its depth */
  unsigned mask;          /* its child mask (the descriptor read) */
  unsigned n, i;          /* candidates, the next one to take */
  double lm[3][2];        /* per axis: lo, mid */
  T ts[3][3];             /* per moving axis: tin, tm, tout */
  struct {
    T entry, exit;        /* the child's clamped entry and its exit */
    unsigned oct;
  } cs[8];                /* steps 3 and 4: the children met, in order of
                             (entry, octant) */
} TN(frame);

static int TN(push_read)(TN(ctx) *c, uint64_t code) {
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

/* Steps 2 to 4 for the node of frame f, of edge 2h, which the ray meets
** over [ten, tex] (ten <= tex); its code, index, mask, lo, tin and tout
** are set.  ten is its clamped entry exactly as the parent computed it for
** the child (entry = max(0, E of its halves), step 3).
**
** The children the ray meets are found in one of two ways.
**
** The sequence, when there are no ties.  At ten the ray is in one child,
** `first`: per moving axis the half it crosses first, unless it crossed
** the mid plane before ten; per parallel axis the half holding o.  Each
** mid plane crossed inside (ten, tex) takes it into the child across that
** plane, so taking those crossings in time order gives the children met in
** order of entry, child k entered at the k-th crossing (at ten for k = 0)
** and left at the next one (at tex for the last); no other child is met.
** No ties means: the crossings differ from each other and from ten and
** tex, and no parallel axis has o in the mid plane.  Then every child met
** is met over an interval of positive length and no two share an entry,
** so the sequence has exactly the children step 3 keeps, in step 4's
** order.  The entries and exits are also the very values (the same bits)
** that step 3's max and min give: child k > 0 enters at the k-th crossing
** and leaves at the next, the only greatest entry and the only least exit
** of its halves; the first child's entry is ten and the last child's exit
** tex, because the halves that bound them are the node's own (a half whose
** mid-plane crossing is before ten, or after tex, is not the one that
** sets the maximum, or the minimum).  So only comparisons of plane times
** decide, in every precision, and only where they would have decided
** anyway; plane times are monotone in the plane.
**
** The list, on a tie: every non-empty child is tested as step 3 says and
** the kept ones are sorted by (entry, octant). */
static inline __attribute__((always_inline)) void TN(enter)(TN(ctx) *c, TN(frame) *f, double h,
                                                           T ten, T tex, const int allmov,
                                                           const unsigned negm) {
  unsigned first = 0, tie = 0, nev = 0, ab[3];
  T tt[3];
  /* 2.  The mid-plane times; the first child and the crossings inside
  ** (ten, tex), in time order (tt, with ab the axis bit of each). */
  for (int a = 0; a < 3; a++) {
    const double mid = f->lm[a][1] = f->lm[a][0] + h;
    if (allmov || c->moving[a]) {
      const T tm = f->ts[a][1] = TPLANE(c, mid, a);
      const unsigned fb = negm >> a & 1u; /* the half crossed first */
      /* Where a comparison has already ruled out "less", equality is
      ** "not greater": one compare instead of two. */
      if (TLT(c, tm, ten)) {
        first |= (fb ^ 1u) << a;
      } else {
        first |= fb << a;
        if (TLT(c, tm, tex)) {
          tie |= !TGT(c, tm, ten);
          unsigned j = nev++;
          for (; j > 0 && !TLT(c, tt[j - 1], tm); j--) {
            tie |= !TGT(c, tt[j - 1], tm);
            tt[j] = tt[j - 1];
            ab[j] = ab[j - 1];
          }
          tt[j] = tm;
          ab[j] = 1u << a;
        } else {
          tie |= !TGT(c, tm, tex);
        }
      }
    } else {
      f->ts[a][1] = TZERO; /* unused on a parallel axis */
      const int in0 = TINSIDE(c, a, f->lm[a][0], mid), in1 = TINSIDE(c, a, mid, f->lm[a][0] + 2 * h);
      tie |= in0 == in1;
      first |= (unsigned)in1 << a;
    }
  }
  const unsigned mask = f->mask;
  unsigned n = 0;
  f->i = 0;
  if (!tie) {
    /* 3, 4: the sequence. */
    unsigned oct = first;
    T en = ten;
    for (unsigned k = 0;; k++) {
      const T ex = k < nev ? tt[k] : tex;
      assert(!TGT(c, en, ex));
      f->cs[n].entry = en;
      f->cs[n].exit = ex;
      f->cs[n].oct = oct;
      n += mask >> oct & 1;
      if (k == nev) break;
      oct ^= ab[k];
      en = ex;
    }
    f->n = n;
    return;
  }

  /* 3. The list: per axis and half, the interval [E, X] of the ray in it;
  ** each non-empty child kept if entry <= exit. */
  c->listed = 1;
  T E[3][2], X[3][2];
  for (int a = 0; a < 3; a++) {
    if (c->moving[a]) {
      const unsigned fb = c->neg[a];
      E[a][fb] = f->ts[a][0];      X[a][fb] = f->ts[a][1];
      E[a][fb ^ 1] = f->ts[a][1];  X[a][fb ^ 1] = f->ts[a][2];
    } else {
      const double lo = f->lm[a][0], mid = f->lm[a][1];
      int in0 = TINSIDE(c, a, lo, mid), in1 = TINSIDE(c, a, mid, lo + 2 * h);
      E[a][0] = in0 ? TNEGINF : TPOSINF; X[a][0] = in0 ? TPOSINF : TNEGINF;
      E[a][1] = in1 ? TNEGINF : TPOSINF; X[a][1] = in1 ? TPOSINF : TNEGINF;
    }
  }
  for (unsigned m = mask; m; m &= m - 1) {
    unsigned oct = (unsigned)__builtin_ctz(m);
    unsigned bx = oct & 1, by = oct >> 1 & 1, bz = oct >> 2;
    T en = E[0][bx], ex = X[0][bx];
    if (TGT(c, E[1][by], en)) en = E[1][by];
    if (TGT(c, E[2][bz], en)) en = E[2][bz];
    if (TLT(c, X[1][by], ex)) ex = X[1][by];
    if (TLT(c, X[2][bz], ex)) ex = X[2][bz];
    if (TLT(c, en, TZERO)) en = TZERO;
    if (TGT(c, en, ex)) continue;
    /* 4. */
    unsigned j = n++;
    while (j > 0 && TGT(c, f->cs[j - 1].entry, en)) { f->cs[j] = f->cs[j - 1]; j--; }
    f->cs[j].entry = en;
    f->cs[j].exit = ex;
    f->cs[j].oct = oct;
  }
  f->n = n;
}

/* Visit the root, which the ray meets over [ten, tex], and everything
** under it.  visit(node) of the header, with the recursion kept in frames
** (st[0] is the root's, its tin and tout set): each visit reads the node (step 1)
** and lists its candidates (steps 2 to 4, enter()); the loop takes the
** deepest frame's next candidate (step 5), pushing a frame for an
** internal child and popping a frame whose candidates are used up or
** cannot beat the best hit. */
static inline __attribute__((always_inline)) void TN(visit)(TN(ctx) *c, TN(frame) *st, T ten, T tex,
                                                           const int allmov) {
  const tg_svo *s = c->s;
  const unsigned negm = c->neg[0] | c->neg[1] << 1 | c->neg[2] << 2;
  const unsigned D = c->D;
  TN(frame) *f = st;
  unsigned depth = 0;                   /* f's */
  double h = (double)(1ull << D) * 0.5; /* half the edge of f's node */
  /* 1. */
  c->steps++;
  if (!TN(push_read)(c, 1)) return;
  f->code = 1;
  f->idx = 0;
  f->mask = s->mask[0][0];
  f->lm[0][0] = f->lm[1][0] = f->lm[2][0] = 0;
  TN(enter)(c, f, h, ten, tex, allmov, negm);
  for (;;) {
    /* 5. */
    if (f->i == f->n) {
    pop:
      if (!depth) return;
      f--;
      depth--;
      h *= 2;
      continue;
    }
    const unsigned oct = f->cs[f->i].oct;
    const T en = f->cs[f->i].entry, ex = f->cs[f->i].exit;
    f->i++;
    const unsigned cd = depth + 1;
    const uint64_t child = f->code << 3 | oct;
    if (TGT(c, en, c->best_t)) goto pop;
    /* Equal entry: the child's voxels have codes child << 3(D-cd) and up;
    ** they can only win if the best lies outside the child's range and
    ** above it. */
    if (TEQ(c, en, c->best_t) && (c->best >> (3 * (D - cd))) <= child) goto pop;
    if (cd == D) {
      /* A voxel: the new best.  Its entered face is the lowest moving
      ** axis whose slab entry is the entry, when that is > 0 (2 * axis,
      ** + 1 through the max side); 0xFF for an entry of 0 (the ray starts
      ** inside or on the voxel). */
      c->best_t = en;
      c->best = child;
      c->best_face = 0xFF;
      for (int a = 0; a < 3; a++) c->best_xyz[a] = (uint32_t)f->lm[a][oct >> a & 1];
      for (int a = 0; a < 3; a++) {
        if (!c->moving[a]) continue;
        const T tin = f->ts[a][(oct >> a & 1) ^ c->neg[a]];
        if (TEQ(c, tin, en) && TGT(c, tin, TZERO)) { c->best_face = (uint8_t)(2 * a + (int)c->neg[a]); break; }
      }
      /* Without a tie on the way (no node of this ray took the list),
      ** every frame's candidates came from the sequence, so a candidate
      ** left in any frame is entered where the one before it, which holds
      ** this voxel, is left; intervals of the sequence have positive
      ** length and nest, so that is after this voxel's entry and no
      ** candidate left can beat it: the frames need not be popped. */
      if (!c->listed) return;
      continue;
    }
    /* 1, for the child. */
    TN(frame) *g = f + 1;
    c->steps++;
    if (!TN(push_read)(c, child)) return;
    g->code = child;
    g->idx = s->first[depth][f->idx] + tg_rank8(f->mask, oct);
    g->mask = s->mask[cd][g->idx];
    const unsigned kb = oct ^ negm; /* per axis: the child is in the half crossed second */
    g->lm[0][0] = f->lm[0][oct & 1];
    g->lm[1][0] = f->lm[1][oct >> 1 & 1];
    g->lm[2][0] = f->lm[2][oct >> 2];
    g->ts[0][0] = f->ts[0][kb & 1];
    g->ts[0][2] = f->ts[0][(kb & 1) + 1];
    g->ts[1][0] = f->ts[1][kb >> 1 & 1];
    g->ts[1][2] = f->ts[1][(kb >> 1 & 1) + 1];
    g->ts[2][0] = f->ts[2][kb >> 2];
    g->ts[2][2] = f->ts[2][(kb >> 2) + 1];
    h *= 0.5;
    depth = cd;
    TN(enter)(c, g, h, en, ex, allmov, negm);
    f = g;
  }
}

/* Cast: set up the ray, test the root cube, visit the root, fill the hit. */
tg_status TNAME(const tg_svo *s, const tg_ray *r, tg_reads *rd, tg_hit *hit) {
  TN(ctx) c;
  c.s = s;
  c.D = s->depth;
  c.r = r;
  c.rd = rd;
  c.best_t = TPOSINF;
  c.best = UINT64_MAX;
  c.best_face = 0xFF;
  c.err = 0;
  c.steps = 0;
  c.listed = 0;
  rd->n = 0;
  int st = TSETUP(&c, r);
  if (st) return (tg_status)st;
  const double size = (double)(1ull << s->depth);
  TN(frame) fr[FMT_MORTON_MAX_DEPTH];
  T en = TZERO, ex = TPOSINF;
  int meets = s->count[0] != 0;
  for (int a = 0; a < 3; a++) {
    c.moving[a] = TMOVING(&c, a);
    c.neg[a] = r->d[a] < 0;
    if (c.moving[a]) {
      T t0 = TPLANE(&c, 0.0, a), t1 = TPLANE(&c, size, a);
      T e = r->d[a] < 0 ? t1 : t0, x = r->d[a] < 0 ? t0 : t1;
      fr[0].ts[a][0] = e;
      fr[0].ts[a][2] = x;
      if (TGT(&c, e, en)) en = e;
      if (TLT(&c, x, ex)) ex = x;
    } else {
      fr[0].ts[a][0] = fr[0].ts[a][2] = TZERO; /* unused on a parallel axis */
      if (!TINSIDE(&c, a, 0.0, size)) meets = 0;
    }
  }
  if (meets && !TGT(&c, en, ex)) {
    /* The root's entry as step 3 computes a child's, max(0, E) in axis
    ** order (it differs from en only in the sign of a zero), which the
    ** sequence gives to the root's first child. */
    T ren = c.moving[0] ? fr[0].ts[0][0] : TNEGINF;
    if (c.moving[1] && TGT(&c, fr[0].ts[1][0], ren)) ren = fr[0].ts[1][0];
    if (c.moving[2] && TGT(&c, fr[0].ts[2][0], ren)) ren = fr[0].ts[2][0];
    if (TLT(&c, ren, TZERO)) ren = TZERO;
    if (c.moving[0] && c.moving[1] && c.moving[2])
      TN(visit)(&c, fr, ren, ex, 1);
    else
      TN(visit)(&c, fr, ren, ex, 0);
  }
  hit->steps = c.steps;
  if (c.err) {
    TTEARDOWN(&c);
    return (tg_status)c.err;
  }
  if (c.best != UINT64_MAX) {
    hit->hit = 1;
    hit->t = TDBL(&c, c.best_t);
    hit->voxel = c.best;
    hit->x = c.best_xyz[0];
    hit->y = c.best_xyz[1];
    hit->z = c.best_xyz[2];
    assert(fmt_morton_encode(hit->x, hit->y, hit->z, c.D) == c.best);
    hit->face = c.best_face;
  } else {
    hit->hit = 0;
    hit->t = INFINITY;
    hit->voxel = 0;
    hit->x = hit->y = hit->z = 0xFFFFFFFFu;
    hit->face = 0xFF;
  }
  TTEARDOWN(&c);
  return TG_OK;
}

#undef TLT
#undef TGT
#undef TEQ
