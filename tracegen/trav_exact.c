/*
** trav_exact.c: the `ordered` and `thesis` traversals with exact
** arithmetic: the oracle.
**
** Every double is a rational, so the index-space ray as given (o and d in
** double) has one true answer; these instantiations of trav_ordered.inc
** and trav_thesis.inc (under one set of precision macros) compute it.  A
** plane time is kept symbolically, as (plane p, axis a), meaning
** (p - o[a]) / d[a]; two times are compared exactly by
** cross-multiplication in GMP integers:
**
**   (p1 - o1) / d1  <  (p2 - o2) / d2
**   <=>  (P1 - O1) * D2 * s  <  (P2 - O2) * D1 * s,   s = sign(D1 * D2)
**
** where O, D and P are o, d and p scaled by 2^E, the least power of two
** that makes every component of o and d an integer (found once per ray).  Comparisons with 0 and +-infinity are by
** sign and kind.  Slow (a few hundred nanoseconds per comparison) and
** exact; the accuracy benchmark and the hard-case suite measure the other
** precisions against it.
*/
#include <assert.h>
#include <gmp.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "tg_internal.h"

enum { XK_NEGINF = 0, XK_ZERO = 1, XK_PLANE = 2, XK_POSINF = 3 };

typedef struct xt {
  int8_t kind;            /* XK_* */
  int8_t axis;            /* XK_PLANE: the axis */
  double p;               /* XK_PLANE: the plane (an integer-valued double) */
} xt;

typedef struct xray {
  mpz_t O[3], D[3];       /* o, d scaled by 2^E */
  int E;                  /* the scale */
  mpz_t a, b, u, v;       /* temporaries */
} xray;

/* Scale o and d by the least 2^E that makes all six integers: each double
** is exactly num / 2^k (mpq_set_d is exact), E is the largest k. */
static int xr_setup(xray *x, const tg_ray *r) {
  mpq_t q;
  mpq_init(q);
  mpz_inits(x->a, x->b, x->u, x->v, NULL);
  const double *v[2] = {r->o, r->d};
  x->E = 0;
  for (int i = 0; i < 2; i++)
    for (int a = 0; a < 3; a++) {
      mpq_set_d(q, v[i][a]);
      int k = (int)mpz_sizeinbase(mpq_denref(q), 2) - 1;
      if (k > x->E) x->E = k;
    }
  for (int a = 0; a < 3; a++) {
    mpz_t *dst[2] = {&x->O[a], &x->D[a]};
    for (int i = 0; i < 2; i++) {
      mpz_init(*dst[i]);
      mpq_set_d(q, v[i][a]);
      int k = (int)mpz_sizeinbase(mpq_denref(q), 2) - 1;
      mpz_mul_2exp(*dst[i], mpq_numref(q), (mp_bitcnt_t)(x->E - k));
    }
  }
  mpq_clear(q);
  return 0;
}

static void xr_teardown(xray *x) {
  mpz_clears(x->a, x->b, x->u, x->v, NULL);
  for (int a = 0; a < 3; a++) mpz_clears(x->O[a], x->D[a], NULL);
}

/* u = (P - O[axis]) for plane time t. */
static void xr_num(xray *x, mpz_t u, const xt *t) {
  mpz_set_d(u, t->p);                /* p is an integer */
  mpz_mul_2exp(u, u, (mp_bitcnt_t)x->E);
  mpz_sub(u, u, x->O[t->axis]);
}

/* Sign of a plane time: sign(P - O) * sign(D). */
static int xr_sign(xray *x, const xt *t) {
  xr_num(x, x->u, t);
  return mpz_sgn(x->u) * mpz_sgn(x->D[t->axis]);
}

static int xr_cmp(xray *x, xt s, xt t) {
  int ks = s.kind, kt = t.kind;
  if (ks != XK_PLANE && kt != XK_PLANE) return (ks > kt) - (ks < kt);
  if (ks == XK_NEGINF || kt == XK_POSINF) return -1;
  if (ks == XK_POSINF || kt == XK_NEGINF) return 1;
  if (ks == XK_ZERO) return -xr_sign(x, &t);
  if (kt == XK_ZERO) return xr_sign(x, &s);
  /* Both planes: compare (Ps - Os) * Dt * sg with (Pt - Ot) * Ds * sg. */
  xr_num(x, x->u, &s);
  xr_num(x, x->v, &t);
  mpz_mul(x->a, x->u, x->D[t.axis]);
  mpz_mul(x->b, x->v, x->D[s.axis]);
  int c = mpz_cmp(x->a, x->b);
  int sg = mpz_sgn(x->D[s.axis]) * mpz_sgn(x->D[t.axis]);
  return c * sg;
}

static double xr_dbl(xray *x, xt t) {
  if (t.kind == XK_NEGINF) return -INFINITY;
  if (t.kind == XK_POSINF) return INFINITY;
  if (t.kind == XK_ZERO) return 0.0;
  mpq_t q, d;
  mpq_inits(q, d, NULL);
  xr_num(x, x->u, &t);
  mpq_set_z(q, x->u);
  mpq_set_z(d, x->D[t.axis]);
  mpq_div(q, q, d);
  double r = mpq_get_d(q);
  mpq_clears(q, d, NULL);
  return r;
}

static const xt XT_ZERO = {XK_ZERO, 0, 0}, XT_NEGINF = {XK_NEGINF, 0, 0}, XT_POSINF = {XK_POSINF, 0, 0};

static inline xt xt_plane(double p, int a) {
  xt t = {XK_PLANE, (int8_t)a, p};
  return t;
}

#define T xt
#define TPREC exact
#define TCTX_FIELDS xray xr;
#define TSETUP(c, r) xr_setup(&(c)->xr, r)
#define TTEARDOWN(c) xr_teardown(&(c)->xr)
#define TMOVING(c, a) ((c)->r->d[a] != 0)
#define TINSIDE(c, a, p0, p1) ((p0) <= (c)->r->o[a] && (c)->r->o[a] <= (p1))
#define TPLANE(c, p, a) xt_plane(p, a)
#define TCMP(c, x, y) xr_cmp(&(c)->xr, x, y)
#define TZERO XT_ZERO
#define TNEGINF XT_NEGINF
#define TPOSINF XT_POSINF
#define TDBL(c, x) xr_dbl(&(c)->xr, x)
#include "trav_instantiate.inc"
