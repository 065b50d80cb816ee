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
  tg_reads *rd;
  int err;                /* TG_E_* once a read could not be stored */
  uint32_t steps;
  T best_t;               /* entry of the best hit so far, +inf when none */
  uint64_t best;          /* its code, UINT64_MAX when none */
  uint8_t best_face;
  TCTX_FIELDS
} TN(ctx);

/* Plane times of the box being visited: at its lower and its upper plane,
** per moving axis (values on parallel axes are never read). */
typedef struct TN(slabs) {
  T t0[3], t1[3];
} TN(slabs);

typedef struct TN(cand) {
  T entry;
  unsigned oct;
} TN(cand);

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

/* The entered face of a box with slabs sl at time entry: the lowest
** moving axis whose slab entry equals it (2 * axis, + 1 when entering
** through the max side), 0xFF when the entry is 0 (the ray starts inside
** or on the box). */
static uint8_t TN(entry_face)(TN(ctx) *c, const TN(slabs) *sl, T entry) {
  for (int a = 0; a < 3; a++) {
    if (!c->moving[a]) continue;
    int neg = c->r->d[a] < 0;
    T lo = neg ? sl->t1[a] : sl->t0[a];
    if (TEQ(c, lo, entry) && TGT(c, lo, TZERO)) return (uint8_t)(2 * a + neg);
  }
  return 0xFF;
}

static void TN(visit)(TN(ctx) *c, unsigned depth, size_t idx, uint64_t code, const double lo[3],
                      double size, const TN(slabs) *sl) {
  const tg_svo *s = c->s;
  c->steps++;
  /* 1. */
  if (!TN(push_read)(c, code)) return;
  unsigned mask = s->mask[depth][idx];

  /* 2. */
  double h = size * 0.5, mid[3];
  T tm[3], E[3][2], X[3][2];
  for (int a = 0; a < 3; a++) {
    mid[a] = lo[a] + h;
    if (c->moving[a]) {
      tm[a] = TPLANE(c, mid[a], a);
      if (c->r->d[a] > 0) {
        E[a][0] = sl->t0[a]; X[a][0] = tm[a];
        E[a][1] = tm[a];     X[a][1] = sl->t1[a];
      } else {
        E[a][0] = tm[a];     X[a][0] = sl->t0[a];
        E[a][1] = sl->t1[a]; X[a][1] = tm[a];
      }
    } else {
      tm[a] = TZERO; /* unused on a parallel axis */
      int in0 = TINSIDE(c, a, lo[a], mid[a]), in1 = TINSIDE(c, a, mid[a], lo[a] + size);
      E[a][0] = in0 ? TNEGINF : TPOSINF; X[a][0] = in0 ? TPOSINF : TNEGINF;
      E[a][1] = in1 ? TNEGINF : TPOSINF; X[a][1] = in1 ? TPOSINF : TNEGINF;
    }
  }

  /* 3, 4. */
  TN(cand) cs[8];
  int n = 0;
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
    int j = n++;
    while (j > 0 && TGT(c, cs[j - 1].entry, en)) { cs[j] = cs[j - 1]; j--; }
    cs[j].entry = en;
    cs[j].oct = oct;
  }

  /* 5. */
  const unsigned cd = depth + 1;
  for (int i = 0; i < n; i++) {
    const TN(cand) *k = &cs[i];
    uint64_t child = code << 3 | k->oct;
    if (TGT(c, k->entry, c->best_t)) break;
    int vs = TEQ(c, k->entry, c->best_t) ? 0 : -1;
    /* Equal entry: the child's voxels have codes child << 3(D-cd) and up;
    ** they can only win if the best lies outside the child's range and
    ** above it. */
    if (vs == 0 && (c->best >> (3 * (c->D - cd))) <= child) break;
    TN(slabs) csl;
    for (int a = 0; a < 3; a++) {
      unsigned b = k->oct >> a & 1;
      csl.t0[a] = b ? tm[a] : sl->t0[a];
      csl.t1[a] = b ? sl->t1[a] : tm[a];
    }
    if (cd == c->D) {
      c->best_t = k->entry;
      c->best = child;
      c->best_face = TN(entry_face)(c, &csl, k->entry);
      continue;
    }
    size_t cidx = s->first[depth][idx] + tg_rank8(mask, k->oct);
    double clo[3];
    for (int a = 0; a < 3; a++) clo[a] = (k->oct >> a & 1) ? mid[a] : lo[a];
    TN(visit)(c, cd, cidx, child, clo, h, &csl);
    if (c->err) return;
  }
}

/* Cast: set up the ray, test the root cube, visit the root, fill the hit. */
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
  const double size = (double)(1ull << s->depth);
  const double lo[3] = {0, 0, 0};
  TN(slabs) sl;
  T en = TZERO, ex = TPOSINF;
  int meets = s->count[0] != 0;
  for (int a = 0; a < 3; a++) {
    c.moving[a] = TMOVING(&c, a);
    if (c.moving[a]) {
      sl.t0[a] = TPLANE(&c, 0.0, a);
      sl.t1[a] = TPLANE(&c, size, a);
      T e = r->d[a] < 0 ? sl.t1[a] : sl.t0[a], x = r->d[a] < 0 ? sl.t0[a] : sl.t1[a];
      if (TGT(&c, e, en)) en = e;
      if (TLT(&c, x, ex)) ex = x;
    } else {
      sl.t0[a] = sl.t1[a] = TZERO; /* unused on a parallel axis */
      if (!TINSIDE(&c, a, 0.0, size)) meets = 0;
    }
  }
  if (meets && !TGT(&c, en, ex)) TN(visit)(&c, 0, 0, 1, lo, size, &sl);
  hit->steps = c.steps;
  if (c.err) {
    TTEARDOWN(&c);
    return (tg_status)c.err;
  }
  if (c.best != UINT64_MAX) {
    hit->hit = 1;
    hit->t = TDBL(&c, c.best_t);
    hit->voxel = c.best;
    fmt_morton_decode(c.best, &hit->x, &hit->y, &hit->z);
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
