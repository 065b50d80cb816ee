/*
** trav_ordered.c: the `ordered` traversal in double precision.
**
** Depth first, front to back, stopping at the nearest leaf (tracegen.md,
** "Traversals").  The reads are the model's: the descriptor of every
** internal node the traversal visits, once per visit, parents before
** children; the root is read when the ray meets the root cube, and a voxel
** is never read (its parent's descriptor says it is a leaf).
**
** Geometry.  All work is in index space, where the node boxes have integer
** corners, so every plane is an exact double.  For a box and an axis a with
** d[a] != 0, the ray is inside the slab between the planes p0 < p1 for t
** between (p0 - o[a]) / d[a] and (p1 - o[a]) / d[a] (in increasing order);
** each such time is computed once per plane by one correctly rounded
** division, and children share their parent's plane times, so two boxes
** that share a plane agree on when the ray crosses it.  With d[a] = +-0
** the ray is parallel to the slab: it is inside for every t when
** p0 <= o[a] <= p1 (exact comparisons), and never otherwise.  Boxes are
** closed: a ray that only touches a box (entry = exit) meets it.
**
** The hit (tracegen.md, "Hit definition") is the occupied voxel with the
** least entry time max(0, per-axis entries), ties broken by the lowest
** Morton code.  Children are visited in order of (entry, octant); a child
** is skipped when its entry is after the best hit so far, or equal to it
** while all its voxels have higher codes than the best.  That finds the
** defined hit exactly (for the rounded plane times) and reads nothing a
** front-to-back caster would not.
**
** Steps:
**   visit(node)
**     1. Read the node's descriptor.
**     2. Compute the mid-plane time of every moving axis.
**     3. For each non-empty child: its per-axis interval from the parent's
**        and mid-plane times, its entry and exit; keep it if it meets the
**        ray at some t >= 0.
**     4. Sort the kept children by (entry, octant).
**     5. In that order: stop at the first child that cannot beat the best
**        hit; a voxel child becomes the best hit, an internal one is
**        visited.
*/
#include <math.h>
#include <stdlib.h>

#include "tg_internal.h"

typedef struct ctx {
  const tg_svo *s;
  unsigned D;
  double o[3], d[3];      /* the ray */
  int moving[3];          /* d[a] != 0 */
  tg_reads *rd;
  int err;                /* TG_E_* once a read could not be stored */
  uint32_t steps;
  double best_t;          /* entry of the best hit so far, +inf when none */
  uint64_t best;          /* its code, UINT64_MAX when none */
  uint8_t best_face;
} ctx;

/* The times of the planes bounding a box on each axis; for a parallel
** axis, whether o is inside the slab instead. */
typedef struct slabs {
  double t0[3], t1[3];    /* time at the lower plane, at the upper plane */
  int in[3];              /* parallel axes: o inside the closed slab */
} slabs;

typedef struct cand {
  double entry, exit;
  unsigned oct;
  uint8_t face;
} cand;

static int push_read(ctx *c, uint64_t code) {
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

/* Entry and exit of a box from its slabs; face is the axis (and side) that
** gave the entry, 0xFF when the ray starts inside.  Returns 0 when the ray
** (t >= 0) misses the closed box. */
static int box_interval(const ctx *c, const slabs *sl, double *entry, double *exit, uint8_t *face) {
  double en = 0.0, ex = INFINITY;
  uint8_t f = 0xFF;
  for (int a = 0; a < 3; a++) {
    if (!c->moving[a]) {
      if (!sl->in[a]) return 0;
      continue;
    }
    double lo = sl->t0[a], hi = sl->t1[a];
    if (c->d[a] < 0) { double tmp = lo; lo = hi; hi = tmp; }
    if (lo > en) { en = lo; f = (uint8_t)(2 * a + (c->d[a] < 0)); }
    if (hi < ex) ex = hi;
  }
  if (en > ex) return 0;
  *entry = en;
  *exit = ex;
  *face = f;
  return 1;
}

static void visit(ctx *c, unsigned depth, size_t idx, uint64_t code, const double lo[3],
                  double size, const slabs *sl) {
  const tg_svo *s = c->s;
  c->steps++;
  /* 1. */
  if (!push_read(c, code)) return;
  unsigned mask = s->mask[depth][idx];

  /* 2. */
  double h = size * 0.5, mid[3], tm[3];
  for (int a = 0; a < 3; a++) {
    mid[a] = lo[a] + h;
    if (c->moving[a]) tm[a] = (mid[a] - c->o[a]) / c->d[a];
  }

  /* 3. */
  cand cs[8];
  int n = 0;
  for (unsigned oct = 0; oct < 8; oct++) {
    if (!(mask >> oct & 1)) continue;
    slabs ch;
    for (int a = 0; a < 3; a++) {
      unsigned b = oct >> a & 1;
      if (c->moving[a]) {
        ch.t0[a] = b ? tm[a] : sl->t0[a];
        ch.t1[a] = b ? sl->t1[a] : tm[a];
      } else {
        double p0 = b ? mid[a] : lo[a], p1 = b ? lo[a] + size : mid[a];
        ch.in[a] = p0 <= c->o[a] && c->o[a] <= p1;
      }
    }
    cand k;
    if (!box_interval(c, &ch, &k.entry, &k.exit, &k.face)) continue;
    k.oct = oct;
    /* 4. Insertion sort by (entry, octant); octants arrive ascending. */
    int j = n++;
    while (j > 0 && cs[j - 1].entry > k.entry) { cs[j] = cs[j - 1]; j--; }
    cs[j] = k;
  }

  /* 5. */
  const unsigned cd = depth + 1;
  for (int i = 0; i < n; i++) {
    const cand *k = &cs[i];
    uint64_t child = code << 3 | k->oct;
    if (k->entry > c->best_t) break;
    /* Equal entry: the child's voxels have codes child << 3(D-cd) and up;
    ** they can only win if the best lies outside the child's range and
    ** above it. */
    if (k->entry == c->best_t && (c->best >> (3 * (c->D - cd))) <= child) break;
    if (cd == c->D) {
      c->best_t = k->entry;
      c->best = child;
      c->best_face = k->face;
      continue;
    }
    size_t cidx = s->first[depth][idx] + (size_t)__builtin_popcount(mask & ((1u << k->oct) - 1));
    double clo[3];
    slabs csl;
    for (int a = 0; a < 3; a++) {
      unsigned b = k->oct >> a & 1;
      clo[a] = b ? mid[a] : lo[a];
      if (c->moving[a]) {
        csl.t0[a] = b ? tm[a] : sl->t0[a];
        csl.t1[a] = b ? sl->t1[a] : tm[a];
      }
    }
    visit(c, cd, cidx, child, clo, h, &csl);
    if (c->err) return;
  }
}

/* Cast: set up the root's slabs and visit it if the ray meets the root
** cube; then fill the hit. */
tg_status tg_trav_ordered_double(const tg_svo *s, const tg_ray *r, tg_reads *rd, tg_hit *hit) {
  ctx c;
  c.s = s;
  c.D = s->depth;
  c.rd = rd;
  c.err = TG_OK;
  c.steps = 0;
  c.best_t = INFINITY;
  c.best = UINT64_MAX;
  c.best_face = 0xFF;
  rd->n = 0;
  const double size = (double)(1ull << s->depth);
  const double lo[3] = {0, 0, 0};
  slabs sl;
  for (int a = 0; a < 3; a++) {
    c.o[a] = r->o[a];
    c.d[a] = r->d[a];
    c.moving[a] = r->d[a] != 0;
    if (c.moving[a]) {
      sl.t0[a] = (0.0 - r->o[a]) / r->d[a];
      sl.t1[a] = (size - r->o[a]) / r->d[a];
    } else {
      sl.in[a] = 0.0 <= r->o[a] && r->o[a] <= size;
    }
  }
  double en, ex;
  uint8_t f;
  if (s->count[0] && box_interval(&c, &sl, &en, &ex, &f)) visit(&c, 0, 0, 1, lo, size, &sl);
  hit->steps = c.steps;
  if (c.err) return (tg_status)c.err;
  if (c.best != UINT64_MAX) {
    hit->hit = 1;
    hit->t = c.best_t;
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
  return TG_OK;
}
