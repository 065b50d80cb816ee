/*
** vox_surface.c: surface voxelization, the rule of scene_vdb.md 4.1.
**
** A voxel is set exactly when its closed box meets a closed triangle of
** the mesh (coordinates already in index space, as doubles).  "Exactly"
** means the decision is right for the real numbers the doubles denote:
** either a floating-point filter whose error bound proves the answer
** decides, or CGAL's exact predicates (vox_cgal.h) do.  No tolerance is
** involved, so a triangle lying in a voxel face sets the voxels on both
** sides of it, always, and results never depend on evaluation order or
** thread count.
**
** Per triangle abc the work is:
**
**   1. Integer bbox.  Voxel i can meet the triangle only if
**      i <= max and i + 1 >= min on every axis, i.e. i in
**      [ceil(min) - 1, floor(max)] clamped to [0, N).  Both bounds are
**      computed exactly (ceil/floor of doubles are exact).
**   2. Degeneracy.  If a, b, c are collinear (an exact predicate) the
**      triangle is a segment or a point.  A point sets every voxel of its
**      integer bbox (those are exactly the closed boxes containing it).  A
**      segment runs between the lexicographically smallest and largest of
**      a, b, c (for collinear points these are the extremes along the
**      line) and each voxel of the bbox is tested with the exact
**      segment/box predicate.
**   3. Filter.  For a proper triangle, a double-precision separating axis
**      test with rigorous error margins (tri_filter, below) classifies each
**      voxel as certainly missed, certainly hit, or unsure.  The voxels
**      visited are those of the bbox whose centre lies within the plane
**      slab |n.(q-a)| <= |n|_1/2 (+ margin), solved per column along the
**      axis where n is largest, so flat triangles do not pay for their
**      whole bbox.
**   4. Exact test.  Unsure voxels go to vox_exact_tri_box.  So every
**      decision is exact: the filter only answers where its margin proves
**      the exact answer.
**
** Triangles are dealt to threads in blocks through an atomic counter; each
** thread fills its own brick table; vox_bset_from_tabs merges them by OR.
*/
#include <assert.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "vox_cgal.h"
#include "vox_int.h"

/* Triangles per work block.  Default 256: small enough that two threads
** finish within a block of each other, large enough that the atomic
** counter is not contended. */
#define SURF_BLOCK 256

/* Error margin of the floating-point filter (step 3), as a fraction of
** the scale of the tested quantity (E^2 W on the normal axis, E W on the
** edge axes, see tri_filter).  Default 2^-40, over 100 times the worst rounding
** error.  Larger values only send more voxels to the exact test; smaller
** ones are unsafe. */
#define FILTER_SLACK 0x1p-40

typedef struct surf_job {
  const double *uvw;           /* index-space vertices */
  const uint32_t *tris;        /* vertex triples */
  size_t ntris;
  unsigned depth;              /* D */
  atomic_size_t next;          /* next triangle block to take */
  atomic_int stop;             /* set on the first failure */
} surf_job;

typedef struct surf_worker {
  surf_job *job;
  vox_btab tab;                /* this thread's voxels */
  vox_status status;           /* first failure of this thread */
  uint64_t candidates;         /* voxels in integer bboxes */
  uint64_t exact;              /* exact predicate calls */
  uint64_t degenerate;         /* collinear triangles */
  uint64_t tris;               /* triangles processed */
} surf_worker;

/* Step 1: the integer range of voxels whose closed box can meet [lo, hi]. */
static inline void axis_range(double lo, double hi, int32_t n, int32_t *r0,
                              int32_t *r1) {
  double a = ceil(lo) - 1, b = floor(hi);
  *r0 = a < 0 ? 0 : (int32_t)a;
  *r1 = b > n - 1 ? n - 1 : (int32_t)b;
}

static inline int lex_less(const double *p, const double *q) {
  if (p[0] != q[0]) return p[0] < q[0];
  if (p[1] != q[1]) return p[1] < q[1];
  return p[2] < q[2];
}

/*
** The floating-point filter of step 3: the separating axis test of a
** triangle against a box (Akenine-Moeller), evaluated in double with error
** margins.  The axes are the triangle normal n and, for each coordinate
** axis e_p and edge E, e_p x E; the three box axes need no test because the
** integer bbox of step 1 already overlaps exactly.  An axis whose computed
** vector is exactly zero (an edge parallel to e_p: fl(q - p) == 0 only when
** q == p, so edges are taken straight from the input vertices) is vacuous
** in exact arithmetic too, and is skipped.
**
** All quantities are computed relative to vertex a, so every coordinate is
** bounded by W = E + M + 2 (E: largest edge component, M: bbox extent).
** Error bound (u = 2^-53, first order): the computed normal is within
** 8uE^2 of the exact one per component, so the computed |n.(q-a)| - r_n
** is within 80uE^2W of the exact value; an edge axis is computed with
** relative error u (edges come straight from the input), so its computed
** gap is within 44uEW.  FILTER_SLACK = 2^-40 is over 100 times these.
** Triangles so small that these quantities could underflow (E < 2^-400)
** skip the filter and go to the exact test.  On
** each axis the filter then says "separated" (gap > slack: the exact test
** must say no), "overlapping" (gap < -slack) or "unsure".  The voxel is
** rejected if some axis is separated, accepted without the exact test if
** every axis overlaps (SAT: no separating axis means intersection), and
** sent to the exact test otherwise.
*/
typedef struct tri_filter {
  int off;                     /* 1: filter disabled, every voxel unsure */
  double n[3];                 /* normal (b - a) x (c - a), computed */
  double rn;                   /* box radius along n */
  double limit;                /* plane-range bound rn + slack (loop bounds) */
  double sn;                   /* slack on the normal axis */
  int ne;                      /* non-vacuous edge axes */
  double al[9], be[9];         /* axis coefficients on the (s, t) coordinates */
  int s[9], t[9];              /* which coordinates */
  double clo[9], chi[9];       /* triangle projection interval (q' = 0) */
  double r[9];                 /* box radius along the axis */
  double se;                   /* slack on the edge axes */
} tri_filter;

static void filter_init(tri_filter *f, const double *a, const double *b,
                        const double *c, const double *lo, const double *hi) {
  /* Edges straight from the input (E_k = P_{k+1} - P_k), so that a
  ** component is computed as 0 exactly when it is 0: vacuous axes are
  ** detected exactly. */
  const double *P[3] = {a, b, c};
  double V[3][3], E[3][3];
  for (int k = 0; k < 3; k++)
    for (int d = 0; d < 3; d++) E[k][d] = P[(k + 1) % 3][d] - P[k][d];
  for (int d = 0; d < 3; d++) {
    V[0][d] = 0;
    V[1][d] = E[0][d];
    V[2][d] = -E[2][d];
  }
  f->n[0] = V[1][1] * V[2][2] - V[1][2] * V[2][1];
  f->n[1] = V[1][2] * V[2][0] - V[1][0] * V[2][2];
  f->n[2] = V[1][0] * V[2][1] - V[1][1] * V[2][0];
  f->rn = 0.5 * (fabs(f->n[0]) + fabs(f->n[1]) + fabs(f->n[2]));
  double Em = 0, M = 0;
  for (int d = 0; d < 3; d++) {
    Em = fmax(Em, fmax(fabs(V[1][d]), fabs(V[2][d])));
    M = fmax(M, hi[d] - lo[d]);
  }
  double W = Em + M + 2;
  f->off = Em < 0x1p-400;
  f->sn = FILTER_SLACK * Em * Em * W;
  f->se = FILTER_SLACK * Em * W;
  f->limit = f->rn + f->sn;
  f->ne = 0;
  for (int p = 0; p < 3; p++) {
    int s = (p + 1) % 3, t = (p + 2) % 3;
    for (int k = 0; k < 3; k++) {
      double al = -E[k][t], be = E[k][s];
      if (al == 0 && be == 0) continue;
      const double *vk = V[k], *vo = V[(k + 2) % 3];
      double ca = al * vk[s] + be * vk[t], cb = al * vo[s] + be * vo[t];
      int i = f->ne++;
      f->al[i] = al;
      f->be[i] = be;
      f->s[i] = s;
      f->t[i] = t;
      f->clo[i] = fmin(ca, cb);
      f->chi[i] = fmax(ca, cb);
      f->r[i] = 0.5 * (fabs(al) + fabs(be));
    }
  }
}

/* -1: certainly no intersection; 1: certainly one; 0: ask the exact test. */
static inline int filter_test(const tri_filter *f, const double *a, const int32_t *q) {
  double qr[3] = {q[0] + 0.5 - a[0], q[1] + 0.5 - a[1], q[2] + 0.5 - a[2]};
  int sure = 1;
  if (f->off) return 0;
  double dist = fabs(f->n[0] * qr[0] + f->n[1] * qr[1] + f->n[2] * qr[2]);
  double gap = dist - f->rn;
  if (gap > f->sn) return -1;
  if (gap >= -f->sn) sure = 0;
  for (int i = 0; i < f->ne; i++) {
    double g = f->al[i] * qr[f->s[i]] + f->be[i] * qr[f->t[i]];
    /* Triangle interval [clo - g, chi - g] against box [-r, r]. */
    double gp = fmax(f->clo[i] - g - f->r[i], -f->r[i] - (f->chi[i] - g));
    if (gp > f->se) return -1;
    if (gp >= -f->se) sure = 0;
  }
  return sure;
}

static vox_status surf_triangle(surf_worker *w, const double *a, const double *b,
                                const double *c) {
  int32_t n = (int32_t)1 << w->job->depth;
  int32_t r0[3], r1[3];
  double lo[3], hi[3];
  vox_status st = VOX_OK;

  /* 1. */
  for (int d = 0; d < 3; d++) {
    lo[d] = fmin(a[d], fmin(b[d], c[d]));
    hi[d] = fmax(a[d], fmax(b[d], c[d]));
    axis_range(lo[d], hi[d], n, &r0[d], &r1[d]);
    if (r0[d] > r1[d]) return VOX_OK;
  }
  w->candidates += (uint64_t)(r1[0] - r0[0] + 1) * (uint64_t)(r1[1] - r0[1] + 1) *
                   (uint64_t)(r1[2] - r0[2] + 1);

  /* 2. */
  if (vox_exact_collinear(a, b, c)) {
    w->degenerate++;
    const double *p = a, *q = a;
    if (lex_less(b, p)) p = b;
    if (lex_less(c, p)) p = c;
    if (lex_less(q, b)) q = b;
    if (lex_less(q, c)) q = c;
    int point = p[0] == q[0] && p[1] == q[1] && p[2] == q[2];
    for (int32_t i = r0[0]; i <= r1[0]; i++)
      for (int32_t j = r0[1]; j <= r1[1]; j++)
        for (int32_t k = r0[2]; k <= r1[2]; k++) {
          if (!point) {
            w->exact++;
            if (!vox_exact_seg_box(p, q, i, j, k)) continue;
          }
          if ((st = vox_btab_set(&w->tab, (uint32_t)i, (uint32_t)j, (uint32_t)k))) return st;
        }
    return VOX_OK;
  }

  /* 3. */
  tri_filter f;
  filter_init(&f, a, b, c, lo, hi);
  /* Loop over the two minor axes of n and solve the range of the major
  ** axis w from the plane test, widened by one voxel each way (the range
  ** only saves iterations; every voxel still gets the full filter). */
  int w_ax = 0;
  for (int d = 1; d < 3; d++)
    if (fabs(f.n[d]) > fabs(f.n[w_ax])) w_ax = d;
  int u_ax = (w_ax + 1) % 3, v_ax = (w_ax + 2) % 3;
  int32_t q[3];
  for (q[u_ax] = r0[u_ax]; q[u_ax] <= r1[u_ax]; q[u_ax]++) {
    double du = f.n[u_ax] * (q[u_ax] + 0.5 - a[u_ax]);
    for (q[v_ax] = r0[v_ax]; q[v_ax] <= r1[v_ax]; q[v_ax]++) {
      double duv = du + f.n[v_ax] * (q[v_ax] + 0.5 - a[v_ax]);
      /* |duv + n_w (x + 1/2 - a_w)| <= limit  for x in [x0, x1] */
      double nw = f.n[w_ax];
      double t0 = (-f.limit - duv) / nw, t1 = (f.limit - duv) / nw;
      if (t0 > t1) { double t = t0; t0 = t1; t1 = t; }
      double x0 = floor(t0 + a[w_ax] - 0.5) - 1, x1 = ceil(t1 + a[w_ax] - 0.5) + 1;
      int32_t w0 = r0[w_ax], w1 = r1[w_ax];
      if (x0 > w0) w0 = x0 > w1 ? w1 + 1 : (int32_t)x0;
      if (x1 < w1) w1 = x1 < w0 ? w0 - 1 : (int32_t)x1;
      for (q[w_ax] = w0; q[w_ax] <= w1; q[w_ax]++) {
        int v = filter_test(&f, a, q);
        if (v < 0) continue;
        if (v == 0) {
          /* 4. */
          w->exact++;
          if (!vox_exact_tri_box(a, b, c, q[0], q[1], q[2])) continue;
        }
        if ((st = vox_btab_set(&w->tab, (uint32_t)q[0], (uint32_t)q[1], (uint32_t)q[2])))
          return st;
      }
    }
  }
  return VOX_OK;
}

static void *surf_main(void *arg) {
  surf_worker *w = arg;
  surf_job *job = w->job;
  for (;;) {
    if (atomic_load(&job->stop)) break;
    size_t t0 = atomic_fetch_add(&job->next, SURF_BLOCK);
    if (t0 >= job->ntris) break;
    size_t t1 = t0 + SURF_BLOCK < job->ntris ? t0 + SURF_BLOCK : job->ntris;
    for (size_t t = t0; t < t1; t++) {
      const uint32_t *v = job->tris + 3 * t;
      vox_status st = surf_triangle(w, job->uvw + 3 * (size_t)v[0],
                                    job->uvw + 3 * (size_t)v[1],
                                    job->uvw + 3 * (size_t)v[2]);
      w->tris++;
      if (st) {
        w->status = st;
        atomic_store(&job->stop, 1);
        return NULL;
      }
    }
  }
  return NULL;
}

/*
** Voxelize the surface:
**   1. set up the shared job and one worker (with its table) per thread;
**   2. run the workers;
**   3. merge the tables into *out and add up the counters.
*/
vox_status vox_surface(const double *uvw, size_t nverts, const uint32_t *tris,
                       size_t ntris, unsigned depth, unsigned threads,
                       vox_bset *out, vox_stats *st, vox_error *err) {
  (void)nverts;
  memset(out, 0, sizeof *out);
  out->depth = depth;
  threads = vox_threads_resolve(threads);

  /* 1. */
  surf_job job;
  job.uvw = uvw;
  job.tris = tris;
  job.ntris = ntris;
  job.depth = depth;
  atomic_init(&job.next, 0);
  atomic_init(&job.stop, 0);
  surf_worker *w = calloc(threads, sizeof *w);
  if (!w) return vox_fail(err, VOX_E_NOMEM, "surface workers");
  vox_status s = VOX_OK;
  for (unsigned i = 0; i < threads; i++) {
    w[i].job = &job;
    if (!s) s = vox_btab_init(&w[i].tab, depth);
  }

  /* 2. */
  if (!s) {
    vox_run_threads(threads, surf_main, w, sizeof *w);
    for (unsigned i = 0; i < threads && !s; i++) s = w[i].status;
  }

  /* 3. */
  if (!s) {
    vox_btab *tabs[VOX_MAX_THREADS];
    for (unsigned i = 0; i < threads; i++) tabs[i] = &w[i].tab;
    s = vox_bset_from_tabs(tabs, threads, depth, out);
  }
  if (!s && st) {
    uint64_t done = 0;
    for (unsigned i = 0; i < threads; i++) {
      st->candidates += w[i].candidates;
      st->exact_tests += w[i].exact;
      st->degenerate += w[i].degenerate;
      done += w[i].tris;
    }
    st->triangles = done;
    st->threads = threads;
    st->surface_voxels = vox_bset_count(out);
    if (done != ntris) s = VOX_E_INTERNAL;
  }
  for (unsigned i = 0; i < threads; i++) vox_btab_free(&w[i].tab);
  free(w);
  if (s) {
    vox_bset_clear(out);
    return vox_fail(err, s, "surface voxelization");
  }
  return VOX_OK;
}

/* vox_estimate: per triangle, a plane of unit normal n crosses
** |n_x| + |n_y| + |n_z| voxels per unit of its area, and an edge adds
** about one voxel per unit of its length to the voxels its triangle
** meets; plus one for the voxel a small triangle lies in.  Triangles of a
** mesh share voxels along their edges, so the sum is above the true count,
** by little where triangles span many voxels (the deep octrees where the
** estimate matters) and by more where they are smaller than a voxel.
** With solid, the interior adds the volume the triangles enclose
** (divergence theorem, so for a closed mesh). */
double vox_estimate(const double *uvw, const uint32_t *tris, size_t ntris, int solid) {
  double surf = 0, vol = 0;
  for (size_t t = 0; t < ntris; t++) {
    const double *a = uvw + 3 * (size_t)tris[3 * t], *b = uvw + 3 * (size_t)tris[3 * t + 1],
                 *c = uvw + 3 * (size_t)tris[3 * t + 2];
    double e1[3], e2[3], e3[3];
    for (int i = 0; i < 3; i++) {
      e1[i] = b[i] - a[i];
      e2[i] = c[i] - a[i];
      e3[i] = c[i] - b[i];
    }
    /* cr = e1 x e2 = 2 * area * n, so |cr_x| + |cr_y| + |cr_z| over 2 is
    ** area * (|n_x| + |n_y| + |n_z|). */
    const double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                          e1[0] * e2[1] - e1[1] * e2[0]};
    surf += 0.5 * (fabs(cr[0]) + fabs(cr[1]) + fabs(cr[2]));
    surf += sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]) +
            sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]) +
            sqrt(e3[0] * e3[0] + e3[1] * e3[1] + e3[2] * e3[2]) + 1;
    if (solid) vol += (a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2]) +
                       a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
  }
  return surf + fabs(vol);
}
