/*
** vox_solid.c: interior fill, the rule of scene_vdb.md 4.2.
**
** A voxel belongs to the solid when it is a surface voxel, or when its
** centre p is inside the mesh by ray parity: the ray from p towards +x
** crosses the mesh an odd number of times.  Rays that pass exactly through
** vertices or edges, or lie in a triangle's plane, are resolved by
** symbolic perturbation (Simulation of Simplicity): the scanline at
** (y, z) is treated as the line at (y + eps, z + eps^2) for an infinitely
** small eps > 0.  That line passes through no vertex and no edge, and is
** parallel to no triangle, so each crossing is counted exactly once, and
** for a closed mesh the count is even along the whole line.
**
** The perturbed 2-D orientation of an edge ab (in the yz plane) against the
** scanline point q is the sign of
**   orient(a, b, q) - (b_z - a_z) eps + (b_y - a_y) eps^2,
** that is the exact orient2d when it is nonzero, else the sign of
** a_z - b_z, else the sign of b_y - a_y (0 only when a and b project to the
** same point).  The line crosses triangle abc when the three edge signs are
** equal and nonzero; that sign s is the sign of n_x, n = (b-a) x (c-a).
** Projections of zero area are never crossed (the three signed values sum
** to zero as polynomials in eps), which covers degenerate triangles.
**
** The fill works per scanline (j, k), the x-line through voxel centres
** (j + 1/2, k + 1/2):
**
**   1. Sort the surface voxels by (z, y, x) and cut each scanline's
**      surface voxels into clusters of consecutive x.  Between clusters lie
**      runs of non-surface voxels.  Two neighbouring voxels of a run are
**      joined by a segment inside their two boxes, which no triangle meets,
**      so a run is all inside or all outside: one decision per run.
**   2. For each triangle and each scanline through its projected bbox,
**      test the perturbed crossing.  The crossing point X lies on the
**      triangle, hence inside the closed box of a surface voxel of that
**      scanline, hence inside exactly one cluster's span.  Find it by a
**      binary search over the scanline's clusters, comparing X with the
**      centre p of the voxel just before each cluster by an exact test
**      (orient3d(a, b, c, p) * s < 0 means X > p_x; it is never 0 because
**      such a p is in no surface voxel).  No floating-point estimate of X
**      is used at all.  Flip that cluster's parity.
**   3. For each scanline, a run is inside when the parity of the clusters
**      to its right is odd.  The run before the first cluster has the
**      parity of all crossings: odd means the mesh is not closed there; it
**      is counted in vox_stats.open_scanlines and never filled, so the
**      fill can never leak to the root boundary.  The run after the last
**      cluster has parity 0.
**   4. Fill inside runs into per-thread brick tables, merge them with the
**      surface set.
**
** Steps 2 and 4 run on worker threads (triangle blocks, then scanline
** blocks); parities are merged by XOR and bricks by OR, so the result does
** not depend on the thread count.
*/
#include <assert.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "fmt.h"
#include "vox_cgal.h"
#include "vox_int.h"

/* Triangles per work block in step 2, scanlines per block in step 4.
** Defaults 256 and 1024; they only balance the threads. */
#define SOLID_TRI_BLOCK 256
#define SOLID_LINE_BLOCK 1024

typedef struct scanlines {
  unsigned depth;              /* D */
  size_t nsl;                  /* scanlines with surface voxels */
  uint64_t *key;               /* nsl keys z << D | y, ascending */
  size_t *first;               /* nsl + 1 offsets into the cluster arrays */
  size_t ncl;                  /* clusters */
  uint32_t *start, *end;       /* cluster x spans, inclusive */
} scanlines;

typedef struct solid_job {
  const double *uvw;           /* index-space vertices */
  const uint32_t *tris;
  size_t ntris;
  const scanlines *sl;
  atomic_size_t next;          /* work counter (triangles, then scanlines) */
  atomic_int stop;             /* set on the first failure */
  const uint8_t *parity;       /* step 4: merged cluster parities */
  atomic_ullong open;          /* step 4: open scanlines */
} solid_job;

typedef struct solid_worker {
  solid_job *job;
  uint8_t *parity;             /* step 2: this thread's cluster flips */
  vox_btab tab;                /* step 4: this thread's fill voxels */
  vox_status status;
} solid_worker;

/* ---- step 1 ---- */

static void scanlines_free(scanlines *s) {
  free(s->key);
  free(s->first);
  free(s->start);
  free(s->end);
  memset(s, 0, sizeof *s);
}

static vox_status scanlines_build(const vox_bset *surf, scanlines *s) {
  unsigned D = surf->depth, lb = vox_brick_levels(D);
  memset(s, 0, sizeof *s);
  s->depth = D;
  uint64_t n64 = vox_bset_count(surf);
  size_t n = (size_t)n64;
  if (n == 0) return VOX_OK;
  uint64_t *p = malloc(n * sizeof *p), *tmp = malloc(n * sizeof *tmp);
  if (!p || !tmp) {
    free(p);
    free(tmp);
    return VOX_E_NOMEM;
  }
  /* Pack z << 2D | y << D | x and sort. */
  size_t o = 0;
  for (size_t i = 0; i < surf->n; i++) {
    uint32_t bx, by, bz;
    fmt_morton_decode(surf->b[i].key, &bx, &by, &bz);
    for (unsigned w = 0; w < 8; w++)
      for (uint64_t m = surf->b[i].m[w]; m; m &= m - 1) {
        unsigned pos = vox_unlocal[w << 6 | (unsigned)__builtin_ctzll(m)];
        uint64_t x = (uint64_t)bx << lb | (pos & 7);
        uint64_t y = (uint64_t)by << lb | (pos >> 3 & 7);
        uint64_t z = (uint64_t)bz << lb | (pos >> 6);
        p[o++] = z << 2 * D | y << D | x;
      }
  }
  vox_radix_sort(p, NULL, n, 3 * D, tmp, NULL);
  free(tmp);
  /* Count scanlines and clusters, then fill. */
  uint64_t xmask = ((uint64_t)1 << D) - 1;
  size_t nsl = 0, ncl = 0;
  for (size_t i = 0; i < n; i++) {
    if (i == 0 || p[i] >> D != p[i - 1] >> D) nsl++, ncl++;
    else if (p[i] != p[i - 1] + 1) ncl++;
  }
  s->key = malloc(nsl * sizeof *s->key);
  s->first = malloc((nsl + 1) * sizeof *s->first);
  s->start = malloc(ncl * sizeof *s->start);
  s->end = malloc(ncl * sizeof *s->end);
  if (!s->key || !s->first || !s->start || !s->end) {
    free(p);
    scanlines_free(s);
    return VOX_E_NOMEM;
  }
  size_t a = 0, c = 0;
  for (size_t i = 0; i < n; i++) {
    uint32_t x = (uint32_t)(p[i] & xmask);
    if (i == 0 || p[i] >> D != p[i - 1] >> D) {
      s->key[a] = p[i] >> D;
      s->first[a++] = c;
      s->start[c] = s->end[c] = x;
      c++;
    } else if (p[i] != p[i - 1] + 1) {
      s->start[c] = s->end[c] = x;
      c++;
    } else {
      s->end[c - 1] = x;
    }
  }
  s->first[a] = c;
  s->nsl = nsl;
  s->ncl = ncl;
  free(p);
  assert(a == nsl && c == ncl);
  return VOX_OK;
}

/* Index of scanline key in s, or (size_t)-1. */
static size_t scanline_find(const scanlines *s, uint64_t key) {
  size_t lo = 0, hi = s->nsl;
  while (lo < hi) {
    size_t mid = lo + (hi - lo) / 2;
    if (s->key[mid] < key) lo = mid + 1;
    else hi = mid;
  }
  return lo < s->nsl && s->key[lo] == key ? lo : (size_t)-1;
}

/* ---- step 2 ---- */

/* Perturbed orientation of edge ab (yz plane) against q; see the essay. */
static inline int orient_sos(const double *a, const double *b, double qy,
                             double qz) {
  int s = vox_exact_orient2d(a[1], a[2], b[1], b[2], qy, qz);
  if (s) return s;
  if (a[2] != b[2]) return a[2] > b[2] ? 1 : -1;
  if (a[1] != b[1]) return b[1] > a[1] ? 1 : -1;
  return 0;
}

/* 1 when the crossing point of triangle abc (orientation s) with the
** scanline at (yc, zc) lies at x > px.  Sets *bad when the exact test is 0,
** which the surface rule makes impossible for the points we pass. */
static inline int crossing_right_of(const double *a, const double *b,
                                    const double *c, int s, double px, double yc,
                                    double zc, int *bad) {
  double p[3] = {px, yc, zc};
  int o = vox_exact_orient3d(a, b, c, p);
  if (o == 0) *bad = 1;
  return o * s < 0;
}

static vox_status solid_triangle(solid_worker *w, const double *a,
                                 const double *b, const double *c) {
  const scanlines *sl = w->job->sl;
  unsigned D = sl->depth;
  int32_t N = (int32_t)1 << D;
  double ylo = fmin(a[1], fmin(b[1], c[1])), yhi = fmax(a[1], fmax(b[1], c[1]));
  double zlo = fmin(a[2], fmin(b[2], c[2])), zhi = fmax(a[2], fmax(b[2], c[2]));
  double j0d = ceil(ylo - 0.5), j1d = floor(yhi - 0.5);
  double k0d = ceil(zlo - 0.5), k1d = floor(zhi - 0.5);
  int32_t j0 = j0d < 0 ? 0 : (int32_t)j0d, j1 = j1d > N - 1 ? N - 1 : (int32_t)j1d;
  int32_t k0 = k0d < 0 ? 0 : (int32_t)k0d, k1 = k1d > N - 1 ? N - 1 : (int32_t)k1d;
  if (j0 > j1 || k0 > k1) return VOX_OK;

  for (int32_t k = k0; k <= k1; k++) {
    double zc = k + 0.5;
    for (int32_t j = j0; j <= j1; j++) {
      double yc = j + 0.5;
      int s = orient_sos(a, b, yc, zc);
      if (!s || orient_sos(b, c, yc, zc) != s || orient_sos(c, a, yc, zc) != s)
        continue;
      size_t li = scanline_find(sl, (uint64_t)k << D | (uint64_t)j);
      if (li == (size_t)-1) return VOX_E_INTERNAL;
      size_t f = sl->first[li], l = sl->first[li + 1];

      /* Binary search, with exact tests, for the last cluster g whose left
      ** probe (centre of the voxel before it) lies left of X; the first
      ** cluster's always does.  Probes grow with g, and X > probe holds
      ** exactly for the clusters up to X's own. */
      int bad = 0;
      size_t lo = f + 1, hi = l;
      while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (crossing_right_of(a, b, c, s, sl->start[mid] - 0.5, yc, zc, &bad)) lo = mid + 1;
        else hi = mid;
      }
      size_t g = lo - 1;
      /* Invariant check: X is left of the probe after the cluster. */
      if (sl->end[g] < (uint32_t)N - 1 &&
          crossing_right_of(a, b, c, s, sl->end[g] + 1.5, yc, zc, &bad))
        return VOX_E_INTERNAL;
      if (bad) return VOX_E_INTERNAL;
      w->parity[g] ^= 1;
    }
  }
  return VOX_OK;
}

static void *solid_cross_main(void *arg) {
  solid_worker *w = arg;
  solid_job *job = w->job;
  for (;;) {
    if (atomic_load(&job->stop)) break;
    size_t t0 = atomic_fetch_add(&job->next, SOLID_TRI_BLOCK);
    if (t0 >= job->ntris) break;
    size_t t1 = t0 + SOLID_TRI_BLOCK < job->ntris ? t0 + SOLID_TRI_BLOCK : job->ntris;
    for (size_t t = t0; t < t1; t++) {
      const uint32_t *v = job->tris + 3 * t;
      vox_status st = solid_triangle(w, job->uvw + 3 * (size_t)v[0],
                                     job->uvw + 3 * (size_t)v[1],
                                     job->uvw + 3 * (size_t)v[2]);
      if (st) {
        w->status = st;
        atomic_store(&job->stop, 1);
        return NULL;
      }
    }
  }
  return NULL;
}

/* ---- steps 3 and 4 ---- */

/* Set voxels x0..x1 (inclusive) of scanline (y, z). */
static vox_status fill_run(vox_btab *t, uint32_t x0, uint32_t x1, uint32_t y,
                           uint32_t z) {
  unsigned lb = t->lb, D = t->depth;
  uint32_t yz = (y & 7) << 3 | (z & 7) << 6;
  for (uint32_t x = x0; x <= x1;) {
    uint32_t bx = x >> lb;
    uint32_t xe = ((bx + 1) << lb) - 1;
    if (xe > x1) xe = x1;
    vox_brick *b = vox_btab_get(t, fmt_morton_encode(bx, y >> lb, z >> lb, D - lb));
    if (!b) return VOX_E_NOMEM;
    for (; x <= xe; x++) {
      unsigned bit = vox_local[(x & 7) | yz];
      b->m[bit >> 6] |= 1ull << (bit & 63);
    }
  }
  return VOX_OK;
}

static void *solid_fill_main(void *arg) {
  solid_worker *w = arg;
  solid_job *job = w->job;
  const scanlines *sl = job->sl;
  unsigned D = sl->depth;
  uint64_t open = 0;
  for (;;) {
    if (atomic_load(&job->stop)) break;
    size_t s0 = atomic_fetch_add(&job->next, SOLID_LINE_BLOCK);
    if (s0 >= sl->nsl) break;
    size_t s1 = s0 + SOLID_LINE_BLOCK < sl->nsl ? s0 + SOLID_LINE_BLOCK : sl->nsl;
    for (size_t li = s0; li < s1; li++) {
      size_t f = sl->first[li], l = sl->first[li + 1];
      uint32_t y = (uint32_t)(sl->key[li] & (((uint64_t)1 << D) - 1));
      uint32_t z = (uint32_t)(sl->key[li] >> D);
      /* 3. Walk clusters right to left with the parity of those passed. */
      unsigned par = 0;
      for (size_t g = l; g-- > f;) {
        par ^= job->parity[g];
        if (g == f) break;
        if (par && sl->end[g - 1] + 1 <= sl->start[g] - 1) {
          vox_status st = fill_run(&w->tab, sl->end[g - 1] + 1, sl->start[g] - 1, y, z);
          if (st) {
            w->status = st;
            atomic_store(&job->stop, 1);
            return NULL;
          }
        }
      }
      if (par) open++;
    }
  }
  atomic_fetch_add(&job->open, open);
  return NULL;
}

/*
** The fill, steps 1-4 of the essay, with the thread plumbing:
**   1. scanlines_build;
**   2. per-thread parity arrays, crossing workers, XOR merge;
**   3-4. per-thread fill tables, fill workers, OR merge with the surface.
*/
vox_status vox_solid(const double *uvw, size_t nverts, const uint32_t *tris,
                     size_t ntris, unsigned depth, unsigned threads,
                     vox_bset *surf, vox_stats *st, vox_error *err) {
  (void)nverts;
  threads = vox_threads_resolve(threads);
  scanlines sl;
  vox_status s = scanlines_build(surf, &sl);
  if (s) return vox_fail(err, s, "solid fill: scanlines");
  if (sl.nsl == 0) return VOX_OK;

  solid_job job;
  memset(&job, 0, sizeof job);
  job.uvw = uvw;
  job.tris = tris;
  job.ntris = ntris;
  job.sl = &sl;
  atomic_init(&job.next, 0);
  atomic_init(&job.stop, 0);
  atomic_init(&job.open, 0);
  solid_worker *w = calloc(threads, sizeof *w);
  uint8_t *par = calloc(sl.ncl, 1);
  if (!w || !par) s = VOX_E_NOMEM;
  for (unsigned i = 0; i < threads && !s; i++) {
    w[i].job = &job;
    w[i].parity = calloc(sl.ncl, 1);
    if (!w[i].parity) s = VOX_E_NOMEM;
  }

  /* 2. */
  if (!s) {
    vox_run_threads(threads, solid_cross_main, w, sizeof *w);
    for (unsigned i = 0; i < threads && !s; i++) s = w[i].status;
  }
  if (!s)
    for (unsigned i = 0; i < threads; i++)
      for (size_t g = 0; g < sl.ncl; g++) par[g] ^= w[i].parity[g];

  /* 3-4. */
  for (unsigned i = 0; i < threads && !s; i++) s = vox_btab_init(&w[i].tab, depth);
  if (!s) {
    job.parity = par;
    atomic_store(&job.next, 0);
    vox_run_threads(threads, solid_fill_main, w, sizeof *w);
    for (unsigned i = 0; i < threads && !s; i++) s = w[i].status;
  }
  vox_bset solid = {NULL, 0, depth};
  if (!s) {
    /* The surface set joins the merge as one more (read-only) table:
    ** vox_bset_from_tabs only reads b and n. */
    vox_btab surf_tab;
    memset(&surf_tab, 0, sizeof surf_tab);
    surf_tab.b = surf->b;
    surf_tab.n = surf->n;
    vox_btab *tabs[VOX_MAX_THREADS + 1];
    tabs[0] = &surf_tab;
    for (unsigned i = 0; i < threads; i++) tabs[i + 1] = &w[i].tab;
    s = vox_bset_from_tabs(tabs, threads + 1, depth, &solid);
  }
  if (!s) {
    vox_bset_clear(surf);
    *surf = solid;
    if (st) st->open_scanlines = atomic_load(&job.open);
  }
  if (w)
    for (unsigned i = 0; i < threads; i++) {
      free(w[i].parity);
      vox_btab_free(&w[i].tab);
    }
  free(w);
  free(par);
  scanlines_free(&sl);
  if (s) return vox_fail(err, s, "solid fill");
  return VOX_OK;
}
