/*
** vox_surface.c: surface voxelization, the rule of scene_vdb.md 4.1.
**
** A voxel is set exactly when its closed box meets a closed triangle of
** the mesh (coordinates already in index space, as doubles).  "Exactly"
** means the decision is made for the real numbers the doubles denote, by
** CGAL's exact predicates (vox_cgal.h); no tolerance is involved, so a
** triangle lying in a voxel face sets the voxels on both sides of it,
** always, and results never depend on evaluation order or thread count.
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
**   3. Pruning.  For a proper triangle, n = (b-a) x (c-a) is computed in
**      double and each voxel of the bbox is first given a plane test: the
**      box [q-1/2, q+1/2] misses the plane when |n.(q-a)| > |n|_1 / 2.  The
**      test only rejects when the computed gap exceeds PLANE_SLACK times
**      E^2 * M (E: largest edge component, M: bbox extent + 2), a bound far
**      above the rounding error of the double evaluation (about
**      60 * 2^-53 * E^2 * M), so it never rejects a voxel the exact test
**      would accept.
**   4. Exact test.  Survivors go to vox_exact_tri_box.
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

/* Safety factor of the plane pre-test (step 3), as a fraction of E^2 * M.
** Default 2^-40, about 128 times the worst rounding error.  Larger values
** only send more voxels to the exact test; smaller ones are unsafe. */
#define PLANE_SLACK 0x1p-40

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
  double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  double nx = e1[1] * e2[2] - e1[2] * e2[1];
  double ny = e1[2] * e2[0] - e1[0] * e2[2];
  double nz = e1[0] * e2[1] - e1[1] * e2[0];
  double r = 0.5 * (fabs(nx) + fabs(ny) + fabs(nz));
  double E = 0, M = 0;
  for (int d = 0; d < 3; d++) {
    E = fmax(E, fmax(fabs(e1[d]), fabs(e2[d])));
    M = fmax(M, hi[d] - lo[d]);
  }
  double limit = r + PLANE_SLACK * E * E * (M + 2);
  double dy[64];  /* n_y (j + 1/2 - a_y) per j, when the range is short */
  int32_t ny_n = r1[1] - r0[1] + 1;
  int cache_y = ny_n <= 64;
  if (cache_y)
    for (int32_t j = 0; j < ny_n; j++) dy[j] = ny * (r0[1] + j + 0.5 - a[1]);

  for (int32_t i = r0[0]; i <= r1[0]; i++) {
    double dx = nx * (i + 0.5 - a[0]);
    for (int32_t j = r0[1]; j <= r1[1]; j++) {
      double dxy = dx + (cache_y ? dy[j - r0[1]] : ny * (j + 0.5 - a[1]));
      for (int32_t k = r0[2]; k <= r1[2]; k++) {
        double dist = dxy + nz * (k + 0.5 - a[2]);
        if (fabs(dist) > limit) continue;
        /* 4. */
        w->exact++;
        if (!vox_exact_tri_box(a, b, c, i, j, k)) continue;
        if ((st = vox_btab_set(&w->tab, (uint32_t)i, (uint32_t)j, (uint32_t)k))) return st;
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
