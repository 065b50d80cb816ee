/*
** synth.c: the synthetic sphere-shell scene and its ordered traversal.
**
** See synth.h for what the scene, the camera and the traversal are.  This
** file has four parts:
**
**   1. Box geometry: distances from the sphere centre to a box, the
**      occupancy test, and the slab test of a ray against a box.
**   2. The scene object and its camera basis.
**   3. The traversal: one recursive visit per node read.
**   4. The voxel count and the tiled pixel order.
**
** Robustness of the slab test.  A node's children share its planes: the
** three planes per axis (low, middle, high) are computed once per node, as
** exact dyadic numbers, and each plane's ray parameter t = (p - o) / dir
** is computed once and shared by the children on both sides of it.  The
** same plane also gives the same t at every depth, because p is exact and
** the formula is the same.  Since rounding is monotone, a child's t range
** on each axis lies inside its parent's, and the two halves of an axis
** meet at exactly the same t, so a ray that meets a node always meets one
** of its children (no ray leaks through a crack between siblings) and
** never meets a child outside its parent.  Axes where the direction is
** exactly zero are handled without dividing: the ray is inside a half iff
** its origin coordinate lies in the closed interval of that half.
*/
#include "synth.h"

#include "fmt.h"

#include <assert.h>
#include <math.h>
#include <stdlib.h>

/* ------------------------------------------------------------------------ */
/* 1. Box geometry                                                          */
/* ------------------------------------------------------------------------ */

/* Distance along one axis from the centre coordinate c to the interval
** [lo, hi]: the nearest (*dmin, 0 when c is inside) and the farthest
** (*dmax). */
static void axis_dist(double lo, double hi, double c, double *dmin,
                      double *dmax) {
  double a = fabs(lo - c), b = fabs(hi - c);
  *dmin = lo > c ? lo - c : (hi < c ? c - hi : 0.0);
  *dmax = a > b ? a : b;
}

/* ------------------------------------------------------------------------ */
/* 2. The scene                                                             */
/* ------------------------------------------------------------------------ */

struct syn_scene {
  syn_info info;                 /* what syn_get_info returns */
  double r2;                     /* radius * radius: the occupancy threshold */
  double tan_half;               /* tan(fov / 2) */
  double aspect;                 /* width / height */
  double fwd[3];                 /* unit view direction */
  double right[3];               /* unit image +x direction */
  double upv[3];                 /* unit image -y direction (up on screen) */
};

static void vsub(const double a[3], const double b[3], double r[3]) {
  r[0] = a[0] - b[0]; r[1] = a[1] - b[1]; r[2] = a[2] - b[2];
}
static void vcross(const double a[3], const double b[3], double r[3]) {
  double x = a[1] * b[2] - a[2] * b[1];
  double y = a[2] * b[0] - a[0] * b[2];
  double z = a[0] * b[1] - a[1] * b[0];
  r[0] = x; r[1] = y; r[2] = z;
}
static void vnorm(double v[3]) {
  double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  v[0] /= l; v[1] /= l; v[2] /= l;
}

syn_scene *syn_create(unsigned depth, unsigned width, unsigned height) {
  syn_scene *s;
  int i;
  if (depth < 1 || depth > FMT_MORTON_MAX_DEPTH || width < 1 || height < 1)
    return NULL;
  s = calloc(1, sizeof *s);
  if (!s) return NULL;
  s->info.depth = depth;
  s->info.width = width;
  s->info.height = height;
  s->info.root_size = 1.0;
  for (i = 0; i < 3; i++) {
    s->info.root_origin[i] = 0.0;
    s->info.centre[i] = SYN_CENTRE;
    s->info.target[i] = SYN_CENTRE;
    s->info.eye[i] = SYN_CENTRE;
    s->info.up[i] = 0.0;
  }
  s->info.eye[2] = SYN_EYE_Z;
  s->info.up[1] = 1.0;
  s->info.radius = SYN_RADIUS;
  s->info.fov = SYN_FOV_DEG;
  s->r2 = SYN_RADIUS * SYN_RADIUS;
  s->tan_half = tan(SYN_FOV_DEG * 0.5 * (M_PI / 180.0));
  s->aspect = (double)width / (double)height;
  vsub(s->info.target, s->info.eye, s->fwd);
  vnorm(s->fwd);
  vcross(s->fwd, s->info.up, s->right);
  vnorm(s->right);
  vcross(s->right, s->fwd, s->upv);
  return s;
}

void syn_free(syn_scene *s) { free(s); }

const syn_info *syn_get_info(const syn_scene *s) { return &s->info; }

int syn_occupied(const syn_scene *s, unsigned d, uint32_t x, uint32_t y,
                 uint32_t z) {
  double size = ldexp(1.0, -(int)d);
  uint32_t c[3];
  double mn = 0.0, mx = 0.0;
  int i;
  assert(d <= s->info.depth);
  c[0] = x; c[1] = y; c[2] = z;
  for (i = 0; i < 3; i++) {
    double a, b;
    assert((uint64_t)c[i] < ((uint64_t)1 << d));
    axis_dist((double)c[i] * size, (double)(c[i] + 1.0) * size, SYN_CENTRE,
              &a, &b);
    mn += a * a;
    mx += b * b;
  }
  return mn <= s->r2 && s->r2 <= mx;
}

/* ------------------------------------------------------------------------ */
/* 3. The traversal                                                         */
/* ------------------------------------------------------------------------ */

/* State of one ray. */
typedef struct ray_ctx {
  const syn_scene *s;
  double o[3];                   /* origin (the eye) */
  double dir[3];                 /* direction, not normalized */
  double inv[3];                 /* 1 / dir, for axes where dir != 0 */
  uint64_t *codes;               /* output buffer */
  size_t cap;                    /* its capacity */
  size_t n;                      /* reads so far (may exceed cap) */
} ray_ctx;

/* Ray range [*t0, *t1] over which the ray is inside the slab [lo, hi] of
** axis i; returns 0 if it never is.  Used for the root only: children
** reuse their parent's plane values (see the file comment). */
static int slab(const ray_ctx *r, int i, double lo, double hi, double *t0,
                double *t1) {
  if (r->dir[i] == 0.0) {
    *t0 = -INFINITY;
    *t1 = INFINITY;
    return lo <= r->o[i] && r->o[i] <= hi;
  } else {
    double a = (lo - r->o[i]) * r->inv[i], b = (hi - r->o[i]) * r->inv[i];
    *t0 = a < b ? a : b;
    *t1 = a < b ? b : a;
    return 1;
  }
}

/* Visit the node `code` at depth d with integer coordinates c[]: read it,
** then visit its non-empty children that the ray meets, front to back.
** Returns 1 when the ray hit a voxel (which ends the whole ray).
**
**   1. Record the read.
**   2. Per axis, the three planes of the node and, for each half, the ray's
**      t range (or whether the origin lies in it, for a zero direction) and
**      the half's nearest and farthest distance to the sphere centre.
**   3. Collect the children that the ray meets at some t >= 0 and that are
**      occupied, sorted by entry t, ties by lower octant.
**   4. Take them in order: a voxel child is a hit; any other is visited.
*/
static int visit(ray_ctx *r, unsigned d, const uint32_t c[3], uint64_t code) {
  const syn_scene *s = r->s;
  double size = ldexp(1.0, -(int)d);
  double tlo[3][2], thi[3][2], dmin2[3][2], dmax2[3][2];
  int inside[3][2];
  double kt[8];                  /* entry t of the kept children, sorted */
  unsigned ko[8];                /* their octants */
  unsigned nk = 0, oct, k;
  int i, h;

  /* 1. */
  if (r->n < r->cap) r->codes[r->n] = code;
  r->n++;

  /* 2. */
  for (i = 0; i < 3; i++) {
    double p[3], t[3];
    p[0] = (double)c[i] * size;
    p[2] = ((double)c[i] + 1.0) * size;
    p[1] = p[0] + 0.5 * size;
    if (r->dir[i] != 0.0) {
      for (h = 0; h < 3; h++) t[h] = (p[h] - r->o[i]) * r->inv[i];
    }
    for (h = 0; h < 2; h++) {
      double a, b;
      if (r->dir[i] != 0.0) {
        inside[i][h] = 1;
        tlo[i][h] = t[h] < t[h + 1] ? t[h] : t[h + 1];
        thi[i][h] = t[h] < t[h + 1] ? t[h + 1] : t[h];
      } else {
        inside[i][h] = p[h] <= r->o[i] && r->o[i] <= p[h + 1];
        tlo[i][h] = -INFINITY;
        thi[i][h] = INFINITY;
      }
      axis_dist(p[h], p[h + 1], SYN_CENTRE, &a, &b);
      dmin2[i][h] = a * a;
      dmax2[i][h] = b * b;
    }
  }

  /* 3. */
  for (oct = 0; oct < 8; oct++) {
    unsigned hx = oct & 1u, hy = oct >> 1 & 1u, hz = oct >> 2 & 1u;
    double t0 = 0.0, t1 = INFINITY, mn, mx;
    if (!inside[0][hx] || !inside[1][hy] || !inside[2][hz]) continue;
    if (tlo[0][hx] > t0) t0 = tlo[0][hx];
    if (tlo[1][hy] > t0) t0 = tlo[1][hy];
    if (tlo[2][hz] > t0) t0 = tlo[2][hz];
    if (thi[0][hx] < t1) t1 = thi[0][hx];
    if (thi[1][hy] < t1) t1 = thi[1][hy];
    if (thi[2][hz] < t1) t1 = thi[2][hz];
    if (t0 > t1) continue;
    mn = dmin2[0][hx] + dmin2[1][hy] + dmin2[2][hz];
    mx = dmax2[0][hx] + dmax2[1][hy] + dmax2[2][hz];
    if (!(mn <= s->r2 && s->r2 <= mx)) continue;
    /* Insertion: octants arrive in increasing order, so an equal t stays
    ** behind the earlier (lower) octant. */
    for (k = nk; k > 0 && kt[k - 1] > t0; k--) {
      kt[k] = kt[k - 1];
      ko[k] = ko[k - 1];
    }
    kt[k] = t0;
    ko[k] = oct;
    nk++;
  }

  /* 4. */
  for (k = 0; k < nk; k++) {
    uint32_t cc[3];
    if (d + 1 == s->info.depth) return 1;
    cc[0] = c[0] << 1 | (ko[k] & 1u);
    cc[1] = c[1] << 1 | (ko[k] >> 1 & 1u);
    cc[2] = c[2] << 1 | (ko[k] >> 2 & 1u);
    if (visit(r, d + 1, cc, fmt_morton_child(code, ko[k]))) return 1;
  }
  return 0;
}

/* Trace one pixel.
**
**   1. Build the ray through the pixel centre.
**   2. Slab-test the root cube; a miss reads nothing.
**   3. Visit the root.
*/
size_t syn_ray(const syn_scene *s, unsigned px, unsigned py, uint64_t *codes,
               size_t cap, int *hit) {
  ray_ctx r;
  double u, v, t0 = 0.0, t1 = INFINITY;
  uint32_t root[3] = {0, 0, 0};
  int i, h = 0;

  assert(px < s->info.width && py < s->info.height);
  assert(codes != NULL || cap == 0);

  /* 1. */
  u = (2.0 * (px + 0.5) / s->info.width - 1.0) * s->tan_half * s->aspect;
  v = (1.0 - 2.0 * (py + 0.5) / s->info.height) * s->tan_half;
  r.s = s;
  r.codes = codes;
  r.cap = cap;
  r.n = 0;
  for (i = 0; i < 3; i++) {
    r.o[i] = s->info.eye[i];
    r.dir[i] = s->fwd[i] + u * s->right[i] + v * s->upv[i];
    r.inv[i] = r.dir[i] != 0.0 ? 1.0 / r.dir[i] : 0.0;
  }

  /* 2. */
  for (i = 0; i < 3; i++) {
    double a, b;
    if (!slab(&r, i, 0.0, 1.0, &a, &b)) goto done;
    if (a > t0) t0 = a;
    if (b < t1) t1 = b;
  }
  if (t0 > t1) goto done;

  /* 3. */
  h = visit(&r, 0, root, 1);

done:
  if (hit) *hit = h;
  return r.n;
}

/* ------------------------------------------------------------------------ */
/* 4. Voxel count and tiled order                                           */
/* ------------------------------------------------------------------------ */

/* Count the occupied voxels.  The scene is symmetric under the mirror
** k -> N-1-k on each axis (which maps every box to one at the same
** distances, exactly), so only the octant i, j, k >= N/2 is counted and
** the result multiplied by 8.  In that octant a voxel's nearest and
** farthest axis distances both grow with its index, so along a column
** (i, j) the voxels with  min2 <= r2  form a prefix [N/2, ka) and those
** with  max2 >= r2  a suffix [kb, N); the column holds ka - kb of them
** when positive.
**
**   1. Loop over columns of the octant; stop a row (or the loop) once the
**      column's nearest point is beyond the radius.
**   2. Estimate ka and kb with a square root, then walk them to the exact
**      boundary with the exact predicates.
*/
uint64_t syn_voxel_count(const syn_scene *s) {
  unsigned depth = s->info.depth;
  uint64_t N = (uint64_t)1 << depth, half = N / 2, i, j, total = 0;
  double size = ldexp(1.0, -(int)depth), r2 = s->r2;

/* Distances of index k >= half along one axis. */
#define DMIN(k) ((double)((k) - half) * size)
#define DMAX(k) ((double)((k) + 1 - half) * size)

  /* 1. */
  for (i = half; i < N; i++) {
    double mi = DMIN(i) * DMIN(i), Mi = DMAX(i) * DMAX(i);
    if (mi > r2) break;
    for (j = half; j < N; j++) {
      double m = mi + DMIN(j) * DMIN(j), M = Mi + DMAX(j) * DMAX(j);
      uint64_t ka, kb;
      double e;
      if (m > r2) break;
      /* 2. */
      e = floor(sqrt(r2 - m) * (double)N);
      ka = e >= (double)(N - half) ? N : half + (uint64_t)e + 1;
      while (ka > half && !(m + DMIN(ka - 1) * DMIN(ka - 1) <= r2)) ka--;
      while (ka < N && m + DMIN(ka) * DMIN(ka) <= r2) ka++;
      if (r2 - M <= 0.0) {
        kb = half;
      } else {
        e = ceil(sqrt(r2 - M) * (double)N);
        kb = e >= (double)(N - half + 1) ? N : half + (uint64_t)e;
        kb = kb > half ? kb - 1 : half;
        while (kb > half && M + DMAX(kb - 1) * DMAX(kb - 1) >= r2) kb--;
        while (kb < N && !(M + DMAX(kb) * DMAX(kb) >= r2)) kb++;
      }
      if (ka > kb) total += ka - kb;
    }
  }
#undef DMIN
#undef DMAX
  return total * 8;
}

int syn_tiles_init(syn_tiles *it, unsigned width, unsigned height,
                   unsigned tile) {
  it->width = width;
  it->height = height;
  it->tile = tile;
  it->x0 = it->y0 = it->dx = it->dy = 0;
  it->done = width == 0 || height == 0 || tile == 0;
  return tile == 0 ? -1 : 0;
}

/* Return the current pixel, then advance: along the tile's row, then to
** the tile's next row, then to the next tile of the row of tiles, then to
** the next row of tiles. */
int syn_tiles_next(syn_tiles *it, unsigned *px, unsigned *py) {
  unsigned tw, th;
  if (it->done) return 0;
  *px = it->x0 + it->dx;
  *py = it->y0 + it->dy;
  tw = it->width - it->x0 < it->tile ? it->width - it->x0 : it->tile;
  th = it->height - it->y0 < it->tile ? it->height - it->y0 : it->tile;
  if (++it->dx < tw) return 1;
  it->dx = 0;
  if (++it->dy < th) return 1;
  it->dy = 0;
  it->x0 += it->tile;
  if (it->x0 < it->width) return 1;
  it->x0 = 0;
  it->y0 += it->tile;
  if (it->y0 >= it->height) it->done = 1;
  return 1;
}
