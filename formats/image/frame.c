/*
** frame.c: status codes, the frame buffer, metadata and camera matrices.
**
** This file holds everything of the image module that touches neither
** OpenEXR nor libpng:
**
**   1. img_strerror(), img_error_format() and the helpers of img_int.h that
**      fill an img_error.
**   2. The frame buffer.  A frame is one allocation: the img_frame struct,
**      then the seven per-pixel arrays back to back (z, hit_x, hit_y, hit_z,
**      reads, unit, face: 25 bytes per pixel), so img_frame_free() is a
**      single free() and the arrays stay where the caller's threads expect
**      them.  img_frame_check() enforces the frame rules of img.h.
**   3. Metadata defaults and range checks.
**   4. The camera basis and the standard OpenEXR matrices worldToCamera and
**      worldToNDC (images.md section 3), computed in double and rounded to
**      float once at the end.
*/
#include "img_int.h"

#include <assert.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------------ */
/* 1. Status codes and errors                                               */
/* ------------------------------------------------------------------------ */

const char *img_strerror(img_status s) {
  switch (s) {
  case IMG_OK:        return "success";
  case IMG_E_IO:      return "I/O error";
  case IMG_E_NOMEM:   return "out of memory";
  case IMG_E_ARG:     return "invalid argument";
  case IMG_E_LIMIT:   return "image larger than the size limit";
  case IMG_E_EXR:     return "OpenEXR error";
  case IMG_E_PNG:     return "libpng error";
  case IMG_E_FORMAT:  return "not an octrace frame";
  case IMG_E_VERSION: return "unsupported octrace image version";
  }
  return "unknown error";
}

img_status img_seterr(img_error *err, img_status st, const char *what) {
  return img_seterrf(err, st, "%s", what ? what : "");
}

img_status img_seterrf(img_error *err, img_status st, const char *fmt, ...) {
  if (err) {
    int saved = errno;
    va_list ap;
    err->status = st;
    err->sys_errno = st == IMG_E_IO ? saved : 0;
    va_start(ap, fmt);
    vsnprintf(err->what, sizeof err->what, fmt, ap);
    va_end(ap);
    errno = saved;
  }
  return st;
}

img_status img_from_fmt(img_error *err, fmt_status st, const fmt_error *fe) {
  /* fmt_afile_open() and fmt_afile_commit() fail only with these three;
  ** FMT_E_STATE (a commit out of order) cannot happen here and would be a
  ** bug, reported as I/O. */
  img_status s = st == FMT_E_NOMEM ? IMG_E_NOMEM : st == FMT_E_ARG ? IMG_E_ARG : IMG_E_IO;
  assert(st == FMT_E_NOMEM || st == FMT_E_ARG || st == FMT_E_IO);
  if (err) {
    err->status = s;
    err->sys_errno = s == IMG_E_IO ? fe->sys_errno : 0;
    snprintf(err->what, sizeof err->what, "%s", fe->what);
  }
  return s;
}

char *img_error_format(const img_error *err, char *buf, size_t n) {
  size_t k;
  if (!buf || n == 0) return buf;
  if (!err) {
    snprintf(buf, n, "%s", img_strerror(IMG_OK));
    return buf;
  }
  snprintf(buf, n, "%s", img_strerror(err->status));
  k = strlen(buf);
  if (err->what[0] && k < n) {
    snprintf(buf + k, n - k, ": %.*s", (int)sizeof err->what, err->what);
    k = strlen(buf);
  }
  if (err->sys_errno && k < n) snprintf(buf + k, n - k, ": %s", strerror(err->sys_errno));
  return buf;
}

/* ------------------------------------------------------------------------ */
/* 2. The frame buffer                                                      */
/* ------------------------------------------------------------------------ */

/* Bytes of the struct before the first array, rounded up so the arrays
** start on a 64-byte boundary relative to the block. */
#define FRAME_HEAD ((sizeof(img_frame) + 63u) & ~(size_t)63u)
#define FRAME_BYTES_PER_PIXEL (4u * 6u + 1u)

img_status img_frame_create(uint32_t width, uint32_t height, img_frame **out) {
  img_frame *f;
  size_t n;
  unsigned char *p;
  if (!out) return IMG_E_ARG;
  *out = NULL;
  if (width == 0 || height == 0) return IMG_E_ARG;
  if (width > IMG_MAX_DIM || height > IMG_MAX_DIM) return IMG_E_LIMIT;
  n = (size_t)width * height;
  if (n > (SIZE_MAX - FRAME_HEAD) / FRAME_BYTES_PER_PIXEL) return IMG_E_LIMIT;
  f = malloc(FRAME_HEAD + n * FRAME_BYTES_PER_PIXEL);
  if (!f) return IMG_E_NOMEM;
  p = (unsigned char *)f + FRAME_HEAD;
  f->width = width;
  f->height = height;
  f->z = (float *)(void *)p;          p += 4 * n;
  f->hit_x = (uint32_t *)(void *)p;   p += 4 * n;
  f->hit_y = (uint32_t *)(void *)p;   p += 4 * n;
  f->hit_z = (uint32_t *)(void *)p;   p += 4 * n;
  f->reads = (uint32_t *)(void *)p;   p += 4 * n;
  f->unit = (uint32_t *)(void *)p;    p += 4 * n;
  f->face = p;
  img_frame_clear(f);
  *out = f;
  return IMG_OK;
}

void img_frame_free(img_frame *f) {
  free(f);                               /* one block, see the file header */
}

void img_frame_clear(img_frame *f) {
  size_t i, n;
  if (!f) return;
  n = (size_t)f->width * f->height;
  for (i = 0; i < n; i++) f->z[i] = INFINITY;
  memset(f->hit_x, 0xFF, 4 * n);
  memset(f->hit_y, 0xFF, 4 * n);
  memset(f->hit_z, 0xFF, 4 * n);
  memset(f->reads, 0, 4 * n);
  memset(f->unit, 0, 4 * n);
  memset(f->face, IMG_FACE_NONE, n);
}

/*
** Check every pixel against the frame rules of img.h.  Steps:
**
**   1. The frame itself: non-NULL arrays, a size within 1..IMG_MAX_DIM.
**   2. Per pixel: a miss (z = +inf) has the miss coordinates and face; a
**      hit has a finite z >= 0, real coordinates and a face 0..5 or
**      UNKNOWN.
**   3. With metadata: unit < units or IMG_UNIT_NONE, and hit coordinates
**      < 2^depth.
*/
img_status img_frame_check(const img_frame *f, const img_meta *m, img_error *err) {
  uint32_t x, y, lim = 0;
  if (!f) return img_seterr(err, IMG_E_ARG, "NULL frame");           /* 1 */
  if (!f->z || !f->hit_x || !f->hit_y || !f->hit_z || !f->reads || !f->unit ||
      !f->face)
    return img_seterr(err, IMG_E_ARG, "frame array is NULL");
  if (f->width == 0 || f->height == 0)
    return img_seterr(err, IMG_E_ARG, "frame has no pixels");
  if (f->width > IMG_MAX_DIM || f->height > IMG_MAX_DIM)
    return img_seterrf(err, IMG_E_LIMIT, "frame %ux%u", f->width, f->height);
  if (m) {
    img_status st = img_meta_check(m, err);
    if (st != IMG_OK) return st;
    lim = 1u << m->depth;                /* depth <= 21 */
  }
  for (y = 0; y < f->height; y++) {
    for (x = 0; x < f->width; x++) {
      size_t i = img_index(f, x, y);
      float z = f->z[i];
      uint32_t hx = f->hit_x[i], hy = f->hit_y[i], hz = f->hit_z[i];
      uint8_t face = f->face[i];
      if (isinf(z) && z > 0) {                                       /* 2 */
        if (hx != IMG_MISS_COORD || hy != IMG_MISS_COORD || hz != IMG_MISS_COORD)
          return img_seterrf(err, IMG_E_ARG,
                             "pixel (%u, %u): a miss (Z = +inf) with hit coordinates",
                             x, y);
        if (face != IMG_FACE_NONE)
          return img_seterrf(err, IMG_E_ARG, "pixel (%u, %u): a miss with face %u",
                             x, y, face);
      } else {
        if (!isfinite(z) || !(z >= 0.0f))
          return img_seterrf(err, IMG_E_ARG,
                             "pixel (%u, %u): Z is %g, neither +inf nor finite >= 0",
                             x, y, (double)z);
        if (hx == IMG_MISS_COORD || hy == IMG_MISS_COORD || hz == IMG_MISS_COORD)
          return img_seterrf(err, IMG_E_ARG,
                             "pixel (%u, %u): a hit (finite Z) with miss coordinates",
                             x, y);
        if (face > IMG_FACE_ZMAX && face != IMG_FACE_UNKNOWN)
          return img_seterrf(err, IMG_E_ARG, "pixel (%u, %u): a hit with face %u",
                             x, y, face);
        if (m && (hx >= lim || hy >= lim || hz >= lim))              /* 3 */
          return img_seterrf(err, IMG_E_ARG,
                             "pixel (%u, %u): voxel (%u, %u, %u) outside depth %d",
                             x, y, hx, hy, hz, (int)m->depth);
      }
      if (m && f->unit[i] >= (uint32_t)m->units && f->unit[i] != IMG_UNIT_NONE)
        return img_seterrf(err, IMG_E_ARG, "pixel (%u, %u): unit %u of %d units", x,
                           y, f->unit[i], (int)m->units);
    }
  }
  return IMG_OK;
}

/* ------------------------------------------------------------------------ */
/* 3. Metadata                                                              */
/* ------------------------------------------------------------------------ */

void img_meta_init(img_meta *m) {
  if (!m) return;
  memset(m, 0, sizeof *m);
  m->eye[2] = -1.0;
  m->up[1] = 1.0;
  m->fov = 60.0;
  m->projection = IMG_PROJ_PERSPECTIVE;
  m->depth = 1;
  m->tile = 1;
  m->units = 1;
}

static void sub3(const double a[3], const double b[3], double out[3]) {
  out[0] = a[0] - b[0];
  out[1] = a[1] - b[1];
  out[2] = a[2] - b[2];
}
static void cross3(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}
static double dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
/* Euclidean length, scaled so that no square overflows or underflows. */
static double len3(const double a[3]) {
  double s = fmax(fabs(a[0]), fmax(fabs(a[1]), fabs(a[2])));
  double b[3];
  if (!(s > 0.0) || !isfinite(s)) return s;
  b[0] = a[0] / s, b[1] = a[1] / s, b[2] = a[2] / s;
  return s * sqrt(dot3(b, b));
}
static int finite3(const double a[3]) {
  return isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2]);
}

/* Smallest sine of the angle between up and the view direction that the
** camera basis accepts; below it right = fwd x up is too short to
** normalize reliably.  Default 1e-9. */
#define IMG_MIN_UP_SINE 1e-9

img_status img_meta_check(const img_meta *m, img_error *err) {
  double d[3], c[3], dl, ul;
  if (!m) return img_seterr(err, IMG_E_ARG, "NULL metadata");
  if (!finite3(m->eye) || !finite3(m->target) || !finite3(m->up))
    return img_seterr(err, IMG_E_ARG, "camera vector not finite");
  if (m->projection != IMG_PROJ_PERSPECTIVE && m->projection != IMG_PROJ_ORTHO)
    return img_seterrf(err, IMG_E_ARG, "unknown projection %d", m->projection);
  if (!isfinite(m->fov) || !(m->fov > 0.0) ||
      (m->projection == IMG_PROJ_PERSPECTIVE && !(m->fov < 180.0)))
    return img_seterrf(err, IMG_E_ARG, "fov %g out of range", m->fov);
  sub3(m->target, m->eye, d);
  dl = len3(d);
  ul = len3(m->up);
  if (!isfinite(dl)) return img_seterr(err, IMG_E_ARG, "eye and target too far apart");
  if (!(dl > 0.0)) return img_seterr(err, IMG_E_ARG, "target equals eye");
  if (!(ul > 0.0)) return img_seterr(err, IMG_E_ARG, "up is zero");
  cross3(d, m->up, c);
  if (!(len3(c) > IMG_MIN_UP_SINE * dl * ul))
    return img_seterr(err, IMG_E_ARG, "up is parallel to the view direction");
  if (m->depth < 1 || m->depth > 21)
    return img_seterrf(err, IMG_E_ARG, "depth %d not in 1..21", (int)m->depth);
  if (m->tile < 1) return img_seterrf(err, IMG_E_ARG, "tile %d < 1", (int)m->tile);
  if (m->units < 1 || m->units > 65535)
    return img_seterrf(err, IMG_E_ARG, "units %d not in 1..65535", (int)m->units);
  if (!memchr(m->scene, 0, sizeof m->scene) ||
      !memchr(m->traversal, 0, sizeof m->traversal) ||
      !memchr(m->precision, 0, sizeof m->precision))
    return img_seterr(err, IMG_E_ARG, "metadata string not NUL terminated");
  return IMG_OK;
}

/* ------------------------------------------------------------------------ */
/* 4. Camera                                                                */
/* ------------------------------------------------------------------------ */

void img_camera_basis(const img_meta *m, img_basis *b) {
  double d[3], l;
  int k;
  sub3(m->target, m->eye, d);
  l = len3(d);
  for (k = 0; k < 3; k++) b->fwd[k] = d[k] / l;
  cross3(b->fwd, m->up, b->right);
  l = len3(b->right);
  for (k = 0; k < 3; k++) b->right[k] /= l;
  cross3(b->right, b->fwd, b->up);       /* unit: right and fwd are orthonormal */
}

/*
** Build worldToCamera (C) and worldToNDC (C P) for row vectors.  Steps:
**
**   1. Check the metadata and the size.
**   2. C: rows 0..2 hold the basis vectors as columns, row 3 the translation
**      -eye in camera coordinates.  Camera space is OpenEXR's: x right, y
**      up, z forward (left-handed).
**   3. P, camera to homogeneous NDC, with a = width/height:
**        perspective, t = tan(fov/2):  X = x/(2at) + z/2, Y = -y/(2t) + z/2,
**                                      Z = 1, W = z;
**        orthographic, h = fov/2:      X = x/(2ah) + 1/2, Y = -y/(2h) + 1/2,
**                                      Z = z, W = 1;
**      so NDC (X/W, Y/W) is (0, 0) at the image's top left corner and (1, 1)
**      at its bottom right corner (outer pixel edges).
**   4. Multiply, round to float.  The screen window width is 2at or 2ah.
**      A camera so far out (or a view so narrow) that a value overflows
**      float is IMG_E_ARG: the file could not hold it.
*/
img_status img_camera_matrices(const img_meta *m, uint32_t width, uint32_t height,
                               float world_to_camera[16], float world_to_ndc[16],
                               float *screen_window_width, img_error *err) {
  img_basis b;
  double c[16], p[16], a, s;
  float cf[16], nf[16], sw;
  int i, j, k;
  img_status st = img_meta_check(m, err);                            /* 1 */
  if (st != IMG_OK) return st;
  if (width == 0 || height == 0) return img_seterr(err, IMG_E_ARG, "empty image");

  img_camera_basis(m, &b);                                           /* 2 */
  for (i = 0; i < 3; i++) {
    c[i * 4 + 0] = b.right[i];
    c[i * 4 + 1] = b.up[i];
    c[i * 4 + 2] = b.fwd[i];
    c[i * 4 + 3] = 0.0;
  }
  c[12] = -dot3(m->eye, b.right);
  c[13] = -dot3(m->eye, b.up);
  c[14] = -dot3(m->eye, b.fwd);
  c[15] = 1.0;

  a = (double)width / (double)height;                                /* 3 */
  memset(p, 0, sizeof p);
  if (m->projection == IMG_PROJ_PERSPECTIVE) {
    s = tan(m->fov * (M_PI / 360.0));    /* tan(fov/2), fov in degrees */
    p[0] = 1.0 / (2.0 * a * s);
    p[5] = -1.0 / (2.0 * s);
    p[8] = 0.5;
    p[9] = 0.5;
    p[11] = 1.0;
    p[14] = 1.0;
  } else {
    s = m->fov / 2.0;
    p[0] = 1.0 / (2.0 * a * s);
    p[5] = -1.0 / (2.0 * s);
    p[10] = 1.0;
    p[12] = 0.5;
    p[13] = 0.5;
    p[15] = 1.0;
  }

  for (i = 0; i < 4; i++) {                                          /* 4 */
    for (j = 0; j < 4; j++) {
      double v = 0.0;
      for (k = 0; k < 4; k++) v += c[i * 4 + k] * p[k * 4 + j];
      cf[i * 4 + j] = (float)c[i * 4 + j];
      nf[i * 4 + j] = (float)v;
      if (!isfinite(cf[i * 4 + j]) || !isfinite(nf[i * 4 + j]))
        return img_seterr(err, IMG_E_ARG, "camera matrices overflow float");
    }
  }
  sw = (float)(2.0 * a * s);
  if (!isfinite(sw) || !(sw > 0.0f))
    return img_seterr(err, IMG_E_ARG, "screen window width overflows float");
  if (world_to_camera) memcpy(world_to_camera, cf, sizeof cf);
  if (world_to_ndc) memcpy(world_to_ndc, nf, sizeof nf);
  if (screen_window_width) *screen_window_width = sw;
  return IMG_OK;
}
