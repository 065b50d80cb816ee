/*
** camera.c: pixels to rays, and the default framing (tracegen.md, "Camera").
**
** The conventions, fixed because other tools recompute rays from a trace
** header:
**   forward f = normalize(target - eye), right r = normalize(f x up),
**   true up u = r x f;  pixel (px, py) has py = 0 at the top and its ray
**   passes through the pixel centre:
**     sx = 2 (px + 0.5) / W - 1,   sy = 1 - 2 (py + 0.5) / H
**   perspective: origin = eye, direction = normalize(f + sx tan(fov/2) (W/H) r
**                + sy tan(fov/2) u), fov the vertical angle;
**   orthographic: origin = eye + sx (fov/2) (W/H) r + sy (fov/2) u,
**                direction = f, fov the vertical view height.
**   Index space: o' = (origin - root_origin) * s, d' = direction * s with
**   s = 2^D / root_size, so the parameter t of o' + t d' is the world
**   distance from the origin.
** Every step is a fixed sequence of double operations, so a tool that
** follows it bit for bit gets the same rays.
*/
#include <math.h>
#include <string.h>

#include "tg_internal.h"

static void sub3(const double a[3], const double b[3], double o[3]) {
  for (int i = 0; i < 3; i++) o[i] = a[i] - b[i];
}
static void cross3(const double a[3], const double b[3], double o[3]) {
  o[0] = a[1] * b[2] - a[2] * b[1];
  o[1] = a[2] * b[0] - a[0] * b[2];
  o[2] = a[0] * b[1] - a[1] * b[0];
}
static double norm3(const double a[3]) { return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
static void normalize3(double a[3]) {
  double n = norm3(a);
  for (int i = 0; i < 3; i++) a[i] /= n;
}

void tg_cam_setup(const tg_camera *c, const tg_place *p, unsigned depth, unsigned width,
                  unsigned height, tg_cam *cb) {
  memset(cb, 0, sizeof *cb);
  sub3(c->target, c->eye, cb->f);
  normalize3(cb->f);
  cross3(cb->f, c->up, cb->r);
  normalize3(cb->r);
  cross3(cb->r, cb->f, cb->u);
  cb->ortho = c->projection == FMT_PROJ_ORTHO;
  double aspect = (double)width / (double)height;
  cb->half_h = cb->ortho ? c->fov / 2 : tan(c->fov * (M_PI / 360.0));
  cb->half_w = cb->half_h * aspect;
  memcpy(cb->eye, c->eye, sizeof cb->eye);
  memcpy(cb->root, p->origin, sizeof cb->root);
  cb->scale = (double)(1ull << depth) / p->size;
  cb->width = width;
  cb->height = height;
}

void tg_cam_ray(const tg_cam *cb, unsigned px, unsigned py, tg_ray *ray) {
  double sx = 2.0 * ((double)px + 0.5) / (double)cb->width - 1.0;
  double sy = 1.0 - 2.0 * ((double)py + 0.5) / (double)cb->height;
  double o[3], d[3];
  for (int i = 0; i < 3; i++) {
    if (cb->ortho) {
      o[i] = cb->eye[i] + sx * cb->half_w * cb->r[i] + sy * cb->half_h * cb->u[i];
      d[i] = cb->f[i];
    } else {
      o[i] = cb->eye[i];
      d[i] = cb->f[i] + sx * cb->half_w * cb->r[i] + sy * cb->half_h * cb->u[i];
    }
  }
  if (!cb->ortho) normalize3(d);
  for (int i = 0; i < 3; i++) {
    ray->o[i] = (o[i] - cb->root[i]) * cb->scale;
    ray->d[i] = d[i] * cb->scale;
  }
}

void tg_camera_ray(const tg_camera *c, const tg_place *p, unsigned depth, unsigned width,
                   unsigned height, unsigned px, unsigned py, tg_ray *r) {
  tg_cam cb;
  tg_cam_setup(c, p, depth, width, height, &cb);
  tg_cam_ray(&cb, px, py, r);
}

/* Default framing: the bounding sphere of [lo, hi] fits both fields of
** view with 5% to spare. */
void tg_camera_default(const double lo[3], const double hi[3], unsigned width, unsigned height,
                       tg_camera *c) {
  memset(c, 0, sizeof *c);
  double centre[3], ext[3];
  for (int i = 0; i < 3; i++) {
    centre[i] = 0.5 * (lo[i] + hi[i]);
    ext[i] = hi[i] - lo[i];
  }
  double radius = 0.5 * norm3(ext);
  if (!(radius > 0)) radius = 1.0;
  const double vfov = 40.0;
  double half_v = vfov * (M_PI / 360.0);
  double half_hz = atan(tan(half_v) * (double)width / (double)height);
  double half = half_v < half_hz ? half_v : half_hz;
  double dist = 1.05 * radius / sin(half);
  c->projection = FMT_PROJ_PERSPECTIVE;
  memcpy(c->target, centre, sizeof centre);
  memcpy(c->eye, centre, sizeof centre);
  c->eye[2] += dist;
  c->up[1] = 1.0;
  c->fov = vfov;
}

tg_status tg_camera_check(const tg_camera *c, const char **what) {
  for (int i = 0; i < 3; i++)
    if (!isfinite(c->eye[i]) || !isfinite(c->target[i]) || !isfinite(c->up[i])) {
      *what = "camera values must be finite";
      return TG_E_ARG;
    }
  double f[3], x[3];
  sub3(c->target, c->eye, f);
  if (norm3(f) == 0) { *what = "eye and target coincide"; return TG_E_ARG; }
  cross3(f, c->up, x);
  if (!(norm3(x) > 1e-12 * norm3(f) * norm3(c->up))) { *what = "up is parallel to the view direction"; return TG_E_ARG; }
  if (c->projection == FMT_PROJ_PERSPECTIVE ? !(c->fov > 0 && c->fov < 180) : !(c->fov > 0) ) {
    *what = c->projection == FMT_PROJ_PERSPECTIVE ? "fov must be in (0, 180) degrees" : "ortho view height must be > 0";
    return TG_E_ARG;
  }
  if (c->projection != FMT_PROJ_PERSPECTIVE && c->projection != FMT_PROJ_ORTHO) { *what = "unknown projection"; return TG_E_ARG; }
  return TG_OK;
}
