/*
** trav_ordered.c: the `ordered` and `thesis` traversals in double, float
** and fixed point.
**
** Depth first, front to back, stopping at the nearest leaf (tracegen.md,
** "Traversals").  The reads are the model's: the descriptor of every
** internal node the traversal visits, once per visit, parents before
** children; the root is read when the ray meets the root cube, and a voxel
** is never read (its parent's descriptor says it is a leaf).
**
** Geometry.  All work is in index space, where the node boxes have integer
** corners, so every plane is an exact double.  For a box and an axis a on
** which the ray moves, the ray is inside the slab between planes p0 < p1
** between the plane times of p0 and p1; with a zero direction component the
** ray is parallel to the slab and inside it for every t when
** p0 <= o[a] <= p1, never otherwise.  Boxes are closed: a ray that only
** touches a box (entry = exit) meets it.  The hit (tracegen.md, "Hit
** definition") is the occupied voxel with the least entry time max(0,
** per-axis entries), ties broken by the lowest Morton code; children are
** visited in order of (entry, octant) and skipped once they cannot beat the
** best hit, which settles ties exactly for the computed plane times and
** reads nothing a front-to-back caster would not.
**
** Each traversal is written once, ordered in trav_ordered.inc and thesis in
** trav_thesis.inc, over the plane-time arithmetic of a precision.  This
** file defines each precision's macros once and instantiates both templates
** under them through trav_instantiate.inc:
**
**   double  t = (p - o) / d, one subtraction and one correctly rounded
**           division in double per plane.
**   float   the ray is rounded to float once (o, d), then
**           t = (p - o) / d in float.  Plane coordinates are exact in float
**           up to 2^24, so only the ray and the times are rounded.
**   fixed   the FPGA-style caster: the direction is scaled so its largest
**           component is +-1 (u = t * max|d| is the parameter), o and the
**           scaled d become signed Q31.32 integers, and a plane's parameter
**           is ((p - o) << 32) / d in 128-bit integers, truncated toward
**           zero and saturated at +-2^62.  A ray with |o| >= 2^30 is out of
**           range (TG_E_ARG).
**
** trav_exact.c instantiates both with exact rational comparisons (GMP).
*/
#include <assert.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "tg_internal.h"

/* ---------------------------------------------------------------- double */
#define T double
#define TSCALAR 1
#define TPREC double
#define TCTX_FIELDS
#define TSETUP(c, r) 0
#define TTEARDOWN(c) ((void)0)
#define TMOVING(c, a) ((c)->r->d[a] != 0)
#define TINSIDE(c, a, p0, p1) ((p0) <= (c)->r->o[a] && (c)->r->o[a] <= (p1))
#define TPLANE(c, p, a) (((p) - (c)->r->o[a]) / (c)->r->d[a])
#define TCMP(c, x, y) (((x) > (y)) - ((x) < (y)))
#define TZERO 0.0
#define TNEGINF (-INFINITY)
#define TPOSINF INFINITY
#define TDBL(c, x) (x)
#include "trav_instantiate.inc"

/* ---------------------------------------------------------------- float */
static int of_setup(float *of, float *df, const tg_ray *r) {
  for (int a = 0; a < 3; a++) {
    of[a] = (float)r->o[a];
    df[a] = (float)r->d[a];
    if (!isfinite(of[a]) || !isfinite(df[a])) return TG_E_ARG;
  }
  return 0;
}
#define T float
#define TSCALAR 1
#define TPREC float
#define TCTX_FIELDS float of[3], df[3];
#define TSETUP(c, r) of_setup((c)->of, (c)->df, r)
#define TTEARDOWN(c) ((void)0)
#define TMOVING(c, a) ((c)->df[a] != 0)
#define TINSIDE(c, a, p0, p1) ((float)(p0) <= (c)->of[a] && (c)->of[a] <= (float)(p1))
#define TPLANE(c, p, a) (((float)(p) - (c)->of[a]) / (c)->df[a])
#define TCMP(c, x, y) (((x) > (y)) - ((x) < (y)))
#define TZERO 0.0f
#define TNEGINF (-INFINITY)
#define TPOSINF INFINITY
#define TDBL(c, x) ((double)(x))
#include "trav_instantiate.inc"

/* ---------------------------------------------------------------- fixed */
#define FX_ONE 4294967296.0                  /* 2^32: Q31.32 */
#define FX_SAT ((int64_t)1 << 62)            /* saturation of parameters */

typedef struct fx_ray {
  int64_t o[3], d[3];                        /* Q31.32 origin, scaled direction */
  double m;                                  /* max |d|: t = u / m */
} fx_ray;

static int fx_setup(fx_ray *f, const tg_ray *r) {
  double m = 0;
  for (int a = 0; a < 3; a++) m = fabs(r->d[a]) > m ? fabs(r->d[a]) : m;
  if (!(m > 0)) return TG_E_ARG;
  f->m = m;
  for (int a = 0; a < 3; a++) {
    if (!(fabs(r->o[a]) < 1073741824.0)) return TG_E_ARG; /* 2^30 */
    f->o[a] = (int64_t)llround(r->o[a] * FX_ONE);
    f->d[a] = (int64_t)llround(r->d[a] / m * FX_ONE);
  }
  return 0;
}

static int64_t fx_plane(const fx_ray *f, double p, int a) {
  __int128 num = (__int128)((int64_t)p * (int64_t)FX_ONE - f->o[a]) * ((__int128)1 << 32);
  __int128 q = num / f->d[a];
  if (q > FX_SAT) return FX_SAT;
  if (q < -FX_SAT) return -FX_SAT;
  return (int64_t)q;
}

#define T int64_t
#define TSCALAR 1
#define TPREC fixed
#define TCTX_FIELDS fx_ray fx;
#define TSETUP(c, r) fx_setup(&(c)->fx, r)
#define TTEARDOWN(c) ((void)0)
#define TMOVING(c, a) ((c)->fx.d[a] != 0)
#define TINSIDE(c, a, p0, p1) \
  ((int64_t)(p0) * (int64_t)FX_ONE <= (c)->fx.o[a] && (c)->fx.o[a] <= (int64_t)(p1) * (int64_t)FX_ONE)
#define TPLANE(c, p, a) fx_plane(&(c)->fx, p, a)
#define TCMP(c, x, y) (((x) > (y)) - ((x) < (y)))
#define TZERO ((int64_t)0)
#define TNEGINF INT64_MIN
#define TPOSINF INT64_MAX
#define TDBL(c, x) ((double)(x) / FX_ONE / (c)->fx.m)
#include "trav_instantiate.inc"
