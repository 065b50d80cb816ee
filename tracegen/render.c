/*
** render.c: tiles to units, and the parallel render (tracegen.md, "Tiles
** and units").
**
** Ray order.  The image is cut into T x T tiles, numbered row-major; edge
** tiles are clipped.  Inside a tile, pixels go in raster order.  A unit's
** rays are its tiles' pixels, tile after tile:
**   block       the tile grid is split into gx x gy rectangles (gx gy = K,
**               the factor pair whose ratio is nearest the tile grid's
**               aspect, ties to the wider), rectangle u = (row-major) goes to
**               unit u, which walks its tiles row-major;
**   interleave  unit u gets tiles u, u + K, u + 2K, ...;
**   octant      every ray is traced once, in the order of all tiles
**               row-major, and each read of node m goes to unit
**               (m & 7) mod K; every unit therefore has every ray, some of
**               them empty.
**
** Jobs.  A job is a run of whole tiles of one unit (for octant: of the
** shared order) holding about cfg->batch rays.  Jobs are listed unit by
** unit in turn (job 0 of every unit, then job 1, ...) and workers claim
** them in list order.  A finished job's reads wait in its buffer until
** every earlier job of the list has been appended to the trace writer; one
** worker at a time appends the finished jobs at the head of the list
** (commit_ready), outside the lock that claims take, so the writer always
** sees a unit's rays in order whatever the threads did, and rendering goes
** on while it appends.
** A worker may run at most JOBS_AHEAD jobs past the oldest job not yet
** committed, which bounds the memory of waiting buffers; the buffers
** themselves are a ring of that many plus one, reused from job to job.
*/
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "tg_internal.h"

/* How far workers may run ahead of the commit point, in jobs per thread.
** Default 4: enough that a slow job rarely stalls the others; each waiting
** job holds its reads (about 8 bytes x reads per ray x batch). */
#define JOBS_AHEAD_PER_THREAD 4
/* Rays per job when tg_config.batch is 0.  Default 2048 (512 2x2 tiles,
** 150 jobs at 640x480): larger jobs take the queue's lock less often,
** smaller ones even out the threads' shares.  It never changes a trace or
** an image, only how the work is cut. */
#define DEFAULT_BATCH 2048

/* Camera rays are made RAY_BATCH at a time, before they are cast: a ray is
** a chain of dependent divisions and a square root, which overlap when
** several are made together instead of each waiting at the start of its
** cast.  Default 16 (a 4x4 tile, or a row of a larger one in pieces);
** the results do not depend on it. */
#define RAY_BATCH 16

/* With a trace, rays are cast straight into their job's read buffer, which
** is kept with tg_direct_room free codes (tg_internal.h), which saves
** copying every read once.  Default 4096 (32 KB): more than any ray of the
** ordered traversal reads on the benchmark scenes; a ray that needs more
** is cast again and copied, with the same result.  Tests set it tiny to
** take that path. */
size_t tg_direct_room = 4096;

/* ------------------------------------------------------------- tiles */

typedef struct tiling {
  unsigned W, H, T, K;
  int assign;
  unsigned ntx, nty;         /* tiles per row, per column */
  unsigned gx, gy;           /* block: rectangles per row, per column */
} tiling;

static void tiling_init(const tg_config *cfg, tiling *t) {
  t->W = cfg->width;
  t->H = cfg->height;
  t->T = cfg->tile;
  t->K = cfg->units;
  t->assign = cfg->assign;
  t->ntx = (t->W + t->T - 1) / t->T;
  t->nty = (t->H + t->T - 1) / t->T;
  t->gx = t->K;
  t->gy = 1;
  if (t->assign == FMT_ASSIGN_BLOCK) {
    double want = log((double)t->ntx / (double)t->nty), best = INFINITY;
    for (unsigned gx = 1; gx <= t->K; gx++) {
      if (t->K % gx) continue;
      unsigned gy = t->K / gx;
      double e = fabs(log((double)gx / (double)gy) - want);
      if (e <= best) { best = e; t->gx = gx; t->gy = gy; }
    }
  }
}

/* Tile rectangle of block unit u: columns [*x0, *x1), rows [*y0, *y1). */
static void block_rect(const tiling *t, unsigned u, unsigned *x0, unsigned *x1, unsigned *y0,
                       unsigned *y1) {
  unsigned bx = u % t->gx, by = u / t->gx;
  *x0 = (unsigned)((uint64_t)bx * t->ntx / t->gx);
  *x1 = (unsigned)((uint64_t)(bx + 1) * t->ntx / t->gx);
  *y0 = (unsigned)((uint64_t)by * t->nty / t->gy);
  *y1 = (unsigned)((uint64_t)(by + 1) * t->nty / t->gy);
}

/* Number of tiles of unit u, and its j-th tile. */
static uint64_t unit_tiles(const tiling *t, unsigned u) {
  uint64_t all = (uint64_t)t->ntx * t->nty;
  if (t->assign == FMT_ASSIGN_OCTANT || t->K == 1) return all;
  if (t->assign == FMT_ASSIGN_INTERLEAVE) return all > u ? (all - u + t->K - 1) / t->K : 0;
  unsigned x0, x1, y0, y1;
  block_rect(t, u, &x0, &x1, &y0, &y1);
  return (uint64_t)(x1 - x0) * (y1 - y0);
}

static void unit_tile(const tiling *t, unsigned u, uint64_t j, unsigned *tx, unsigned *ty) {
  uint64_t k;
  if (t->assign == FMT_ASSIGN_OCTANT || t->K == 1) {
    k = j;
  } else if (t->assign == FMT_ASSIGN_INTERLEAVE) {
    k = u + j * t->K;
  } else {
    unsigned x0, x1, y0, y1;
    block_rect(t, u, &x0, &x1, &y0, &y1);
    *tx = x0 + (unsigned)(j % (x1 - x0));
    *ty = y0 + (unsigned)(j / (x1 - x0));
    return;
  }
  *tx = (unsigned)(k % t->ntx);
  *ty = (unsigned)(k / t->ntx);
}

/* A unit's tiles in order from its j-th on, one step at a time without
** unit_tile()'s divisions (two per tile, measured at several percent of
** a render of small tiles). */
typedef struct tile_walk {
  const tiling *t;
  unsigned tx, ty;           /* the current tile */
  unsigned x0, x1;           /* block: the rectangle's columns */
  unsigned dx, dy;           /* interleave: K as columns and rows */
} tile_walk;

static void walk_start(const tiling *t, unsigned u, uint64_t j, tile_walk *w) {
  w->t = t;
  unit_tile(t, u, j, &w->tx, &w->ty);
  w->x0 = w->x1 = w->dx = w->dy = 0;
  if (t->assign == FMT_ASSIGN_OCTANT || t->K == 1) {
    w->dx = 1;
  } else if (t->assign == FMT_ASSIGN_INTERLEAVE) {
    w->dx = t->K % t->ntx;
    w->dy = t->K / t->ntx;
  } else {
    unsigned y0, y1;
    block_rect(t, u, &w->x0, &w->x1, &y0, &y1);
  }
}

static void walk_next(tile_walk *w) {
  if (w->x1) { /* block */
    if (++w->tx == w->x1) { w->tx = w->x0; w->ty++; }
    return;
  }
  w->tx += w->dx;
  w->ty += w->dy;
  if (w->tx >= w->t->ntx) { w->tx -= w->t->ntx; w->ty++; }
}

static unsigned tile_w(const tiling *t, unsigned tx) {
  unsigned x = tx * t->T;
  return t->W - x < t->T ? t->W - x : t->T;
}
static unsigned tile_h(const tiling *t, unsigned ty) {
  unsigned y = ty * t->T;
  return t->H - y < t->T ? t->H - y : t->T;
}

uint64_t tg_unit_rays(const tg_config *cfg, unsigned u) {
  tiling t;
  tiling_init(cfg, &t);
  if (u >= t.K) return 0;
  uint64_t n = 0, nt = unit_tiles(&t, u);
  for (uint64_t j = 0; j < nt; j++) {
    unsigned tx, ty;
    unit_tile(&t, u, j, &tx, &ty);
    n += (uint64_t)tile_w(&t, tx) * tile_h(&t, ty);
  }
  return n;
}

void tg_unit_pixel(const tg_config *cfg, unsigned u, uint64_t i, unsigned *px, unsigned *py) {
  tiling t;
  tiling_init(cfg, &t);
  uint64_t nt = unit_tiles(&t, u);
  for (uint64_t j = 0; j < nt; j++) {
    unsigned tx, ty;
    unit_tile(&t, u, j, &tx, &ty);
    uint64_t n = (uint64_t)tile_w(&t, tx) * tile_h(&t, ty);
    if (i < n) {
      *px = tx * t.T + (unsigned)(i % tile_w(&t, tx));
      *py = ty * t.T + (unsigned)(i / tile_w(&t, tx));
      return;
    }
    i -= n;
  }
  *px = *py = 0xFFFFFFFFu;
}

/* ------------------------------------------------------------- one ray */

/* The bound (m NULL: ordered's).
**   1. Visits per depth d: a line meets at most 7n - 6 of the closed cells
**      of an n^3 grid, n = 2^d (each crossing of an interior plane adds at
**      most 2^k - 1 new cells when k <= 3 planes are crossed at once: at
**      most 7/3 per crossing over at most 3(n - 1) crossings; a line lying
**      in a plane meets at most 6n - 4 cells, in two planes 4n).  ordered
**      and thesis read each internal node they meet at most once.  This
**      holds in every precision whose plane times are monotone in the
**      plane and distinct for distinct planes of one axis.
**   2. restart and shortstack:N read a node of depth d, plus its d
**      ancestors on a restart, which happens only at depths
**      d <= D - 1 - N (trav_restart.c: the run of held states never starts
**      deeper than D - 1 - N). */
size_t tg_max_reads(const tg_svo *s, const tg_method *m) {
  const int stacked = m && (m->traversal == FMT_TRAV_RESTART || m->traversal == FMT_TRAV_SHORTSTACK);
  const size_t N = m && m->traversal == FMT_TRAV_SHORTSTACK ? m->stack : 0;
  size_t n = 0;
  for (unsigned d = 0; d < s->depth; d++) {
    /* 1. */
    size_t visits = 7 * ((size_t)1 << d) - 6;
    /* 2. */
    size_t per = stacked && d >= 1 && d + N + 1 <= s->depth ? 1 + (size_t)d : 1;
    n += visits * per;
  }
  return n;
}

/* The traversal table: per (traversal, precision) its function, none where
** not implemented.  restart and shortstack take the stack size. */
typedef tg_status (*trav_fn)(const tg_svo *, const tg_ray *, tg_reads *, tg_hit *);
typedef tg_status (*stack_fn)(const tg_svo *, const tg_ray *, unsigned, tg_reads *, tg_hit *);
typedef struct trav {
  trav_fn plain;             /* ordered, thesis */
  stack_fn stacked;          /* restart (stack 0), shortstack */
} trav;
static const trav TRAVERSALS[4][4] = {
  [FMT_TRAV_ORDERED] = {
    [FMT_PREC_FLOAT] = {tg_trav_ordered_float, NULL},
    [FMT_PREC_DOUBLE] = {tg_trav_ordered_double, NULL},
    [FMT_PREC_FIXED] = {tg_trav_ordered_fixed, NULL},
    [FMT_PREC_EXACT] = {tg_trav_ordered_exact, NULL},
  },
  [FMT_TRAV_THESIS] = {
    [FMT_PREC_FLOAT] = {tg_trav_thesis_float, NULL},
    [FMT_PREC_DOUBLE] = {tg_trav_thesis_double, NULL},
    [FMT_PREC_FIXED] = {tg_trav_thesis_fixed, NULL},
    [FMT_PREC_EXACT] = {tg_trav_thesis_exact, NULL},
  },
  [FMT_TRAV_RESTART] = {
    [FMT_PREC_FLOAT] = {NULL, tg_trav_restart_float},
    [FMT_PREC_DOUBLE] = {NULL, tg_trav_restart_double},
    [FMT_PREC_FIXED] = {NULL, tg_trav_restart_fixed},
    [FMT_PREC_EXACT] = {NULL, tg_trav_restart_exact},
  },
  [FMT_TRAV_SHORTSTACK] = {
    [FMT_PREC_FLOAT] = {NULL, tg_trav_restart_float},
    [FMT_PREC_DOUBLE] = {NULL, tg_trav_restart_double},
    [FMT_PREC_FIXED] = {NULL, tg_trav_restart_fixed},
    [FMT_PREC_EXACT] = {NULL, tg_trav_restart_exact},
  },
};

static const trav *find_traversal(const tg_method *m) {
  if (m->traversal < 0 || m->traversal > FMT_TRAV_SHORTSTACK || m->precision < 0 ||
      m->precision > FMT_PREC_EXACT)
    return NULL;
  const trav *t = &TRAVERSALS[m->traversal][m->precision];
  return t->plain || t->stacked ? t : NULL;
}

int tg_method_supported(const tg_method *m) { return find_traversal(m) != NULL; }

static tg_status trace_one(const tg_svo *s, const tg_method *m, const tg_ray *r, tg_reads *rd,
                           tg_hit *hit) {
  const trav *t = find_traversal(m);
  if (!t) return TG_E_ARG;
  if (t->plain) return t->plain(s, r, rd, hit);
  return t->stacked(s, r, m->traversal == FMT_TRAV_SHORTSTACK ? m->stack : 0, rd, hit);
}

tg_status tg_trace_ray(const tg_svo *s, const tg_method *m, const tg_ray *r, uint64_t *reads,
                       size_t cap, size_t *nreads, tg_hit *hit) {
  for (int a = 0; a < 3; a++)
    if (!isfinite(r->o[a]) || !isfinite(r->d[a])) return TG_E_ARG;
  if (r->d[0] == 0 && r->d[1] == 0 && r->d[2] == 0) return TG_E_ARG;
  tg_reads rd = {reads, 0, cap, 1};
  tg_status st = trace_one(s, m, r, &rd, hit);
  *nreads = rd.n;
  return st;
}

/* ------------------------------------------------------------- render */

/* The buffers a job fills: its rays' reads, lengths and hit flags.  They
** live in a ring owned by the render and are reused, never freed per job:
** job j uses ring[j % nring], free again by the time j is claimed (see
** worker()). */
typedef struct jbuf {
  uint64_t *reads;           /* all reads of the job's rays, ray after ray */
  size_t nreads, cap;
  uint32_t *len;             /* reads per ray */
  uint8_t *hit;              /* hit flag per ray */
  size_t rcap;               /* rays len and hit have room for */
} jbuf;

/* Room for at least `need` reads in b->reads, doubling; 0 when out of
** memory (b unchanged). */
static int jbuf_reserve(jbuf *b, size_t need) {
  if (b->cap >= need) return 1;
  size_t cap = b->cap ? b->cap : need;
  while (cap < need) cap *= 2;
  uint64_t *p = realloc(b->reads, cap * sizeof *p);
  if (!p) return 0;
  b->reads = p;
  b->cap = cap;
  return 1;
}

typedef struct job {
  unsigned unit;             /* its unit (octant: 0, shared order) */
  uint64_t tile0, ntiles;    /* tiles [tile0, tile0 + ntiles) of the unit */
  uint64_t nrays;
  int done;                  /* 1 rendered, waiting for commit; 2 committed */
  jbuf *b;                   /* its buffers while claimed */
} job;

/* Screen-space cull rectangle: the pixels whose rays can meet the root
** cube lie in [x0, x1] x [y0, y1].  Computed per image from the projection
** of the cube's corners (inflated by a relative 1e-6 and then by 2 pixels,
** so rounding never culls a ray that meets the cube); `all` when the
** projection is unbounded (a corner at or behind the eye).  Rays outside
** are misses with no reads, which is what their traversal would give, at
** no cost: with the default framing most of the image does not see the
** root cube at all.  The rectangle is tight there, the cube being seen
** nearly face on: on the bunny benchmark it admits 583696 of the 2073600
** rays and 574564 of them meet the cube, so a tighter (per-row) cull
** would save little. */
typedef struct cull {
  int all;                   /* no culling */
  long x0, x1, y0, y1;       /* inclusive pixel bounds */
} cull;

static void cull_init(const tg_cam *cb, const tg_config *cfg, unsigned depth, cull *cu) {
  const double N = (double)(1ull << depth), pad = 1e-6 * N;
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  cu->all = 1;
  for (int k = 0; k < 8; k++) {
    double v[3], x = 0, y = 0, z = 0;
    for (int a = 0; a < 3; a++) {
      double idx = (k >> a & 1) ? N + pad : -pad;
      double wpt = cb->root[a] + idx / cb->scale;          /* world corner */
      v[a] = wpt - cb->eye[a];
    }
    for (int a = 0; a < 3; a++) {
      x += v[a] * cb->r[a];
      y += v[a] * cb->u[a];
      z += v[a] * cb->f[a];
    }
    if (!cb->ortho) {
      if (!(z > 1e-9 * (fabs(x) + fabs(y) + fabs(z)))) return; /* at or behind the eye */
      x /= z;
      y /= z;
    }
    double px = (x / cb->half_w + 1) * 0.5 * cfg->width - 0.5;
    double py = (1 - y / cb->half_h) * 0.5 * cfg->height - 0.5;
    if (!isfinite(px) || !isfinite(py)) return;
    xmin = px < xmin ? px : xmin;
    xmax = px > xmax ? px : xmax;
    ymin = py < ymin ? py : ymin;
    ymax = py > ymax ? py : ymax;
  }
  /* The projection of a convex box is the hull of its corners'. */
  if (xmin < -1e9 || xmax > 1e9 || ymin < -1e9 || ymax > 1e9) return;
  cu->all = 0;
  cu->x0 = (long)floor(xmin) - 2;
  cu->x1 = (long)ceil(xmax) + 2;
  cu->y0 = (long)floor(ymin) - 2;
  cu->y1 = (long)ceil(ymax) + 2;
}

static inline int culled(const cull *cu, unsigned px, unsigned py) {
  return !cu->all && ((long)px < cu->x0 || (long)px > cu->x1 || (long)py < cu->y0 || (long)py > cu->y1);
}

typedef struct render {
  const tg_svo *s;
  cull cu;
  const tg_config *cfg;
  tiling t;
  tg_cam cam;
  fmt_trace_writer *w;
  tg_frame *frame;
  job *jobs;
  size_t njobs;
  jbuf *ring;                /* ahead + 1 job buffers, reused */
  size_t nring;
  atomic_size_t next;        /* next job to claim */
  size_t committed_floor;    /* lowest job index not yet committed */
  size_t ahead;              /* claim limit past committed_floor */
  pthread_mutex_t mu;        /* guards claims, done flags, the floor, err */
  pthread_mutex_t cmu;       /* held by the one worker that commits */
  pthread_cond_t cv;         /* signalled when committed_floor moves */
  tg_status err;
  fmt_status wst;
  tg_progress_fn progress;
  void *user;
  atomic_uint_fast64_t rays_done, hits, reads, steps;
  uint64_t total_rays;
} render;

/* Append one ray of unit u to the writer, holding back rays that read
** nothing and hit nothing: *run counts those not yet appended, which go in
** with one fmt_tw_empty() before the next other ray (or at flush_empty()).
** Most rays of an image that does not fill with the scene are such; a
** run of them in one call measured 2-3% faster with -o than a call per
** ray, which fmt_tw_ray hands to fmt_tw_empty one at a time. */
static fmt_status append_ray(fmt_trace_writer *w, uint32_t u, const uint64_t *c, size_t n, int hit,
                             uint64_t *run) {
  if (!n && !hit) {
    ++*run;
    return FMT_OK;
  }
  if (*run) {
    fmt_status st = fmt_tw_empty(w, u, *run);
    *run = 0;
    if (st) return st;
  }
  return fmt_tw_ray(w, u, c, n, hit);
}

static fmt_status flush_empty(fmt_trace_writer *w, uint32_t u, uint64_t *run) {
  fmt_status st = *run ? fmt_tw_empty(w, u, *run) : FMT_OK;
  *run = 0;
  return st;
}

/* Append the reads of job j to the writer (octant: split by unit through
** the worker's scratch list). */
static tg_status commit_job(render *R, job *jb, tg_reads *scratch) {
  if (!R->w) return TG_OK;
  const unsigned K = R->t.K;
  if (R->t.assign == FMT_ASSIGN_OCTANT && K > 1) {
    /* Each ray's reads are split among the units by octant, (m & 7) mod K,
    ** in one counting pass into the scratch list (stable, so each unit's
    ** share keeps the ray's order); then every unit gets its share of the
    ** ray, units 8 and up none.  The scratch list grows to the job's
    ** longest ray (no a priori bound: restart's is large). */
    const unsigned B = K < 8 ? K : 8;   /* the units that can get reads */
    unsigned char unit_of[8];            /* octant -> unit */
    for (unsigned o = 0; o < 8; o++) unit_of[o] = (unsigned char)(o % K);
    size_t longest = 1;
    for (uint64_t i = 0; i < jb->nrays; i++) longest = jb->b->len[i] > longest ? jb->b->len[i] : longest;
    if (longest > scratch->cap) {
      uint64_t *p = realloc(scratch->c, longest * sizeof *p);
      if (!p) return TG_E_NOMEM;
      scratch->c = p;
      scratch->cap = longest;
    }
    uint64_t *run = calloc(K, sizeof *run); /* per unit, empty shares held back */
    if (!run) return TG_E_NOMEM;
    fmt_status st = FMT_OK;
    size_t off = 0;
    for (uint64_t i = 0; i < jb->nrays && !st; i++) {
      const uint64_t *rr = jb->b->reads + off;
      const uint32_t len = jb->b->len[i];
      off += len;
      size_t cnt[8] = {0}, at[8];
      for (uint32_t k = 0; k < len; k++) cnt[unit_of[rr[k] & 7]]++;
      at[0] = 0;
      for (unsigned u = 1; u < B; u++) at[u] = at[u - 1] + cnt[u - 1];
      for (uint32_t k = 0; k < len; k++) scratch->c[at[unit_of[rr[k] & 7]]++] = rr[k];
      size_t start = 0;
      for (unsigned u = 0; u < K && !st; u++) {
        const size_t n = u < B ? cnt[u] : 0;
        st = append_ray(R->w, u, scratch->c + start, n, jb->b->hit[i], &run[u]);
        start += n;
      }
    }
    for (unsigned u = 0; u < K && !st; u++) st = flush_empty(R->w, u, &run[u]);
    free(run);
    if (st) { R->wst = st; return TG_E_TRACE; }
    return TG_OK;
  }
  size_t off = 0;
  uint64_t run = 0;
  for (uint64_t i = 0; i < jb->nrays; i++) {
    fmt_status st =
        append_ray(R->w, jb->unit, jb->b->reads + off, jb->b->len[i], jb->b->hit[i], &run);
    if (st) { R->wst = st; return TG_E_TRACE; }
    off += jb->b->len[i];
  }
  fmt_status st = flush_empty(R->w, jb->unit, &run);
  if (st) { R->wst = st; return TG_E_TRACE; }
  return TG_OK;
}

/* Rays [z0, r) of a job's buffers read nothing and hit nothing. */
static void zero_rays(jbuf *b, uint64_t z0, uint64_t r) {
  if (r > z0) {
    memset(b->len + z0, 0, (r - z0) * sizeof *b->len);
    memset(b->hit + z0, 0, r - z0);
  }
}

/* Render job j into its buffers and the frame.
**   1. For each tile of the job, each pixel in raster order: make the
**      ray (RAY_BATCH pixels' rays at a time), cast it (with a trace,
**      straight into the job's read buffer), fill the frame.
**   2. Count rays, hits, reads and steps. */
static tg_status run_job(render *R, job *jb, tg_reads *rd) {
  const tg_config *cfg = R->cfg;
  uint64_t hits = 0, steps = 0, reads = 0, r = 0;
  jbuf *b = jb->b;
  if (jb->nrays > b->rcap) {
    uint32_t *l = realloc(b->len, jb->nrays * sizeof *l);
    if (l) b->len = l;
    uint8_t *h = l ? realloc(b->hit, jb->nrays) : NULL;
    if (!h) return TG_E_NOMEM;
    b->hit = h;
    b->rcap = jb->nrays;
  }
  b->nreads = 0;
  const int keep = R->w != NULL;
  tg_frame *fr = R->frame;
  tile_walk tw;
  if (jb->ntiles) walk_start(&R->t, jb->unit, jb->tile0, &tw);
  uint64_t z0 = 0;                      /* rays [z0, r) of culled tiles, not yet zeroed */
  for (uint64_t j = 0; j < jb->ntiles; j++) {
    if (j) walk_next(&tw);
    const unsigned tx = tw.tx, ty = tw.ty;
    unsigned w = tile_w(&R->t, tx), h = tile_h(&R->t, ty);
    /* The tile's pixels in raster order, RAY_BATCH at a time: their rays
    ** first, then their casts (see RAY_BATCH).  A tile wholly outside the
    ** cull rectangle is all misses with no reads; without a frame to fill
    ** that is two stores per pixel, made once for a whole run of such
    ** tiles instead of twice per tile (1-2% of the bunny benchmark). */
    const uint64_t np = (uint64_t)w * h;  /* 2^32 for a 65536 x 65536 tile */
    if (!fr && !R->cu.all && ((long)(tx * R->t.T + w - 1) < R->cu.x0 || (long)(tx * R->t.T) > R->cu.x1 ||
                              (long)(ty * R->t.T + h - 1) < R->cu.y0 || (long)(ty * R->t.T) > R->cu.y1)) {
      r += np;
      continue;
    }
    zero_rays(b, z0, r);
    z0 = r + np;
    for (uint64_t p0 = 0; p0 < np; p0 += RAY_BATCH) {
      const uint64_t p1 = np - p0 < RAY_BATCH ? np : p0 + RAY_BATCH;
      tg_ray ray[RAY_BATCH];
      const unsigned x0 = (unsigned)(p0 % w), y0 = (unsigned)(p0 / w);
      unsigned xx = x0, yy = y0;
      for (uint64_t q = p0; q < p1; q++) {
        unsigned px = tx * R->t.T + xx, py = ty * R->t.T + yy;
        if (!culled(&R->cu, px, py)) tg_cam_ray(&R->cam, px, py, &ray[q - p0]);
        if (++xx == w) { xx = 0; yy++; }
      }
      xx = x0, yy = y0;
      for (uint64_t q = p0; q < p1; q++, r++) {
        unsigned px = tx * R->t.T + xx, py = ty * R->t.T + yy;
        if (++xx == w) { xx = 0; yy++; }
        tg_hit hit;
        size_t nr = 0; /* the ray's reads */
        if (culled(&R->cu, px, py)) {
          hit.hit = 0;
          hit.t = INFINITY;
          hit.x = hit.y = hit.z = 0xFFFFFFFFu;
          hit.face = 0xFF;
          hit.steps = 0;
        } else if (keep) {
          /* Cast straight into the job's buffer, through a fixed view of
          ** its free room; a ray that does not fit is cast again into the
          ** worker's list and copied. */
          const size_t room = tg_direct_room ? tg_direct_room : 1;
          if (!jbuf_reserve(b, b->nreads + room)) return TG_E_NOMEM;
          tg_reads view = {b->reads + b->nreads, 0, b->cap - b->nreads, 1};
          tg_status st = trace_one(R->s, &cfg->method, &ray[q - p0], &view, &hit);
          nr = view.n;
          if (st == TG_E_LIMIT) {
            st = trace_one(R->s, &cfg->method, &ray[q - p0], rd, &hit);
            if (st) return st;
            nr = rd->n;
            if (!jbuf_reserve(b, b->nreads + nr)) return TG_E_NOMEM;
            memcpy(b->reads + b->nreads, rd->c, nr * sizeof *rd->c);
          } else if (st) {
            return st;
          }
          b->nreads += nr;
        } else {
          tg_status st = trace_one(R->s, &cfg->method, &ray[q - p0], rd, &hit);
          if (st) return st;
          nr = rd->n;
        }
        b->len[r] = (uint32_t)nr;
        b->hit[r] = (uint8_t)hit.hit;
        hits += (uint64_t)hit.hit;
        steps += hit.steps;
        reads += nr;
        if (fr) {
          size_t pix = (size_t)py * cfg->width + px;
          if (fr->z) fr->z[pix] = hit.hit ? (float)hit.t : INFINITY;
          if (fr->hit_x) fr->hit_x[pix] = hit.x;
          if (fr->hit_y) fr->hit_y[pix] = hit.y;
          if (fr->hit_z) fr->hit_z[pix] = hit.z;
          if (fr->reads) fr->reads[pix] = (uint32_t)nr;
          if (fr->unit) fr->unit[pix] = R->t.assign == FMT_ASSIGN_OCTANT && R->t.K > 1 ? 0xFFFFFFFFu : jb->unit;
          if (fr->face) fr->face[pix] = hit.hit && hit.face == 0xFF ? 0xFE : hit.face;
        }
      }
    }
  }
  zero_rays(b, z0, r);
  atomic_fetch_add(&R->hits, hits);
  atomic_fetch_add(&R->steps, steps);
  atomic_fetch_add(&R->reads, reads);
  atomic_fetch_add(&R->rays_done, jb->nrays);
  return TG_OK;
}

/* Append every finished job at the commit floor, in job order.  Jobs are
** committed strictly in list order, which keeps each unit's rays in order
** (a unit's jobs appear in the list in its ray order).  One worker at a
** time commits, holding cmu but not mu, so the others go on rendering and
** claiming while it appends.
**   1. Become the committer, or leave it to the one there is.
**   2. While the floor job is rendered: take it, append it outside mu,
**      mark it committed, advance the floor, wake waiting claimers.
**   3. After letting go of cmu, look once more: a job that finished while
**      this worker held cmu found it taken and left its commit to us. */
static void commit_ready(render *R, tg_reads *scratch) {
  for (;;) {
    /* 1. */
    if (pthread_mutex_trylock(&R->cmu)) return;
    /* 2. */
    pthread_mutex_lock(&R->mu);
    while (!R->err && R->committed_floor < R->njobs && R->jobs[R->committed_floor].done == 1) {
      job *nx = &R->jobs[R->committed_floor];
      pthread_mutex_unlock(&R->mu);
      tg_status cs = commit_job(R, nx, scratch);
      pthread_mutex_lock(&R->mu);
      if (cs && !R->err) R->err = cs;
      nx->b = NULL;
      nx->done = 2;
      R->committed_floor++;
      pthread_cond_broadcast(&R->cv);
    }
    if (R->err) pthread_cond_broadcast(&R->cv);
    pthread_mutex_unlock(&R->mu);
    pthread_mutex_unlock(&R->cmu);
    /* 3. */
    pthread_mutex_lock(&R->mu);
    int more = !R->err && R->committed_floor < R->njobs && R->jobs[R->committed_floor].done == 1;
    pthread_mutex_unlock(&R->mu);
    if (!more) return;
  }
}

/* Worker: claim, render, then commit every job whose turn has come. */
static void *worker(void *arg) {
  render *R = arg;
  tg_reads rd = {NULL, 0, 0, 0};       /* the ray being cast */
  tg_reads scratch = {NULL, 0, 0, 0};  /* octant: one unit's share of a ray */
  for (;;) {
    /* Claim the next job, waiting while too far ahead of the commits. */
    pthread_mutex_lock(&R->mu);
    size_t j = atomic_load(&R->next);
    while (!R->err && j < R->njobs && j >= R->committed_floor + R->ahead) {
      pthread_cond_wait(&R->cv, &R->mu);
      j = atomic_load(&R->next);
    }
    if (R->err || j >= R->njobs) { pthread_mutex_unlock(&R->mu); break; }
    atomic_store(&R->next, j + 1);
    job *jb = &R->jobs[j];
    /* j < committed_floor + ahead and nring = ahead + 1, so the job that
    ** used this slot before, j - nring, is below the floor: committed. */
    jb->b = &R->ring[j % R->nring];
    pthread_mutex_unlock(&R->mu);

    tg_status st = run_job(R, jb, &rd);
    if (R->progress) R->progress(R->user, atomic_load(&R->rays_done), R->total_rays);

    pthread_mutex_lock(&R->mu);
    if (st && !R->err) R->err = st;
    jb->done = 1;
    pthread_mutex_unlock(&R->mu);
    commit_ready(R, &scratch);
  }
  free(rd.c);
  free(scratch.c);
  return NULL;
}

/* Plan the jobs: per unit, runs of whole tiles of about `batch` rays; then
** list them unit by unit in turn. */
static tg_status plan_jobs(render *R, unsigned batch) {
  const tiling *t = &R->t;
  const unsigned K = (t->assign == FMT_ASSIGN_OCTANT) ? 1 : t->K;
  job **per = calloc(K, sizeof *per);
  size_t *nper = calloc(K, sizeof *nper), total = 0;
  if (!per || !nper) { free(per); free(nper); return TG_E_NOMEM; }
  tg_status st = TG_OK;
  for (unsigned u = 0; u < K && !st; u++) {
    uint64_t nt = unit_tiles(t, u), j = 0;
    size_t cap = 0;
    tile_walk tw;
    if (nt) walk_start(t, u, 0, &tw);
    while (j < nt) {
      job jb;
      memset(&jb, 0, sizeof jb);
      jb.unit = u;
      jb.tile0 = j;
      while (j < nt && jb.nrays < batch) {
        jb.nrays += (uint64_t)tile_w(t, tw.tx) * tile_h(t, tw.ty);
        jb.ntiles++;
        j++;
        if (j < nt) walk_next(&tw);
      }
      if (nper[u] == cap) {
        cap = cap ? cap * 2 : 64;
        job *p = realloc(per[u], cap * sizeof *p);
        if (!p) { st = TG_E_NOMEM; break; }
        per[u] = p;
      }
      per[u][nper[u]++] = jb;
      R->total_rays += jb.nrays;
    }
    total += nper[u];
  }
  if (!st) {
    R->jobs = calloc(total ? total : 1, sizeof *R->jobs);
    if (!R->jobs) st = TG_E_NOMEM;
  }
  for (size_t round = 0; !st && R->njobs < total; round++)
    for (unsigned u = 0; u < K; u++)
      if (round < nper[u]) R->jobs[R->njobs++] = per[u][round];
  for (unsigned u = 0; u < K; u++) free(per[u]);
  free(per);
  free(nper);
  return st;
}

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Render.
**   1. Check the configuration; plan the jobs.
**   2. Run the workers (the calling thread is one of them).
**   3. Collect the totals. */
tg_status tg_render(const tg_svo *s, const tg_config *cfg, fmt_trace_writer *w, tg_frame *frame,
                    tg_progress_fn progress, void *user, tg_stats *stats, fmt_status *wst) {
  const char *what;
  if (wst) *wst = FMT_OK;
  if (cfg->width < 1 || cfg->height < 1 || cfg->tile < 1 || cfg->units < 1 ||
      cfg->units > FMT_MAX_UNITS || cfg->assign < 0 || cfg->assign > FMT_ASSIGN_OCTANT ||
      !(cfg->place.size > 0) || tg_camera_check(&cfg->camera, &what))
    return TG_E_ARG;
  if (!find_traversal(&cfg->method)) return TG_E_ARG;
  double t0 = now();
  render R;
  memset(&R, 0, sizeof R);
  R.s = s;
  R.cfg = cfg;
  R.w = w;
  R.frame = frame;
  R.progress = progress;
  R.user = user;
  tiling_init(cfg, &R.t);
  tg_cam_setup(&cfg->camera, &cfg->place, s->depth, cfg->width, cfg->height, &R.cam);
  cull_init(&R.cam, cfg, s->depth, &R.cu);
  /* 1. */
  tg_status st = plan_jobs(&R, cfg->batch ? cfg->batch : DEFAULT_BATCH);
  unsigned threads = cfg->threads;
  if (!threads) {
    long c = sysconf(_SC_NPROCESSORS_ONLN);
    threads = c > 0 ? (unsigned)c : 1;
  }
  if (threads > 256) threads = 256;
  R.ahead = (size_t)threads * JOBS_AHEAD_PER_THREAD;
  R.nring = R.ahead + 1;
  R.ring = calloc(R.nring, sizeof *R.ring);
  if (!R.ring && !st) st = TG_E_NOMEM;
  atomic_init(&R.next, 0);
  atomic_init(&R.rays_done, 0);
  atomic_init(&R.hits, 0);
  atomic_init(&R.reads, 0);
  atomic_init(&R.steps, 0);
  pthread_mutex_init(&R.mu, NULL);
  pthread_mutex_init(&R.cmu, NULL);
  pthread_cond_init(&R.cv, NULL);

  /* 2. */
  if (!st) {
    pthread_t tid[256];
    unsigned started = 0;
    for (unsigned i = 1; i < threads; i++) {
      if (pthread_create(&tid[started], NULL, worker, &R)) { R.err = TG_E_THREAD; break; }
      started++;
    }
    worker(&R);
    for (unsigned i = 0; i < started; i++) pthread_join(tid[i], NULL);
    st = R.err;
  }

  /* 3. */
  if (stats) {
    stats->rays = atomic_load(&R.rays_done);
    stats->hits = atomic_load(&R.hits);
    stats->reads = atomic_load(&R.reads);
    stats->steps = atomic_load(&R.steps);
    stats->seconds = now() - t0;
  }
  if (wst) *wst = R.wst;
  for (size_t i = 0; R.ring && i < R.nring; i++) {
    free(R.ring[i].reads);
    free(R.ring[i].len);
    free(R.ring[i].hit);
  }
  free(R.ring);
  free(R.jobs);
  pthread_mutex_destroy(&R.mu);
  pthread_mutex_destroy(&R.cmu);
  pthread_cond_destroy(&R.cv);
  return st;
}
