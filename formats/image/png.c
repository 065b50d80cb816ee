/*
** png.c: PNG previews of a frame (libpng), images.md section 5.
**
** A preview is an 8-bit RGB PNG, one image row per frame row (row 0 on
** top), in one of two modes:
**
**   shaded  every hit pixel is a grey: a base grey per axis of the entered
**           face, times an ambient plus diffuse term for a directional light
**           placed at the camera, times a depth cue that darkens the
**           farthest hit to half the nearest.  Misses are the background.
**   heat    every pixel with reads > 0 takes colour img_heat_index(reads,
**           scale) of a 256-entry viridis colormap; the scale is the 99th
**           percentile or the maximum of the nonzero reads.  Pixels with 0
**           reads are the background.  An optional legend strip below the
**           image shows the colormap from 0 to the scale.
**
** Text chunks record the mode and, for heat maps, the norm and the scale,
** so the colours can be read back as numbers.
**
** The colormap is built from 17 control points of matplotlib's viridis
** (CC0), sampled at t = i/16 and rounded to 8 bits, by
**   /usr/bin/python3 -c "from matplotlib import colormaps as c; m=c['viridis'];
**     [print([round(255*v) for v in m(i/16)[:3]]) for i in range(17)]"
** and interpolated linearly in between (img_colormap()).
**
** libpng reports errors by longjmp() out of its calls.  Everything that
** the error path needs (the row buffer, the atomic file) is set up before
** setjmp() and not changed after it, so no local needs to be volatile.
*/
#include "img_int.h"

#include <assert.h>
#include <errno.h>
#include <math.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef OCTRACE_VERSION
#define OCTRACE_VERSION "unknown"
#endif

/* ------------------------------------------------------------------------ */
/* Colormap and heat scale                                                  */
/* ------------------------------------------------------------------------ */

#define CMAP_POINTS 17
static const uint8_t CMAP[CMAP_POINTS][3] = {
  { 68,   1,  84}, { 72,  24, 106}, { 71,  45, 123}, { 66,  64, 134},
  { 59,  82, 139}, { 51,  99, 141}, { 44, 114, 142}, { 38, 130, 142},
  { 33, 145, 140}, { 31, 160, 136}, { 40, 174, 128}, { 63, 188, 115},
  { 94, 201,  98}, {132, 212,  75}, {173, 220,  48}, {216, 226,  25},
  {253, 231,  37},
};

/* Colour i: position i*16/255 along the control points, in integers
** (weight f/255 on the upper point, rounded to nearest). */
void img_colormap(unsigned i, uint8_t rgb[3]) {
  unsigned s, k, f, c;
  if (i > 255) i = 255;
  s = i * (CMAP_POINTS - 1);
  k = s / 255;
  f = s - k * 255;
  if (k >= CMAP_POINTS - 1) {
    k = CMAP_POINTS - 2;
    f = 255;
  }
  for (c = 0; c < 3; c++)
    rgb[c] = (uint8_t)((CMAP[k][c] * (255 - f) + CMAP[k + 1][c] * f + 127) / 255);
}

/* The k-th smallest (1-based) nonzero value of v[0..n), k >= 1 and at most
** the number of nonzero values.  Radix selection on 11, 11 and 10 bits:
** each pass histograms the digit of the values that share the prefix
** chosen so far and picks the bucket holding rank k.  O(n), no allocation. */
static uint32_t kth_nonzero(const uint32_t *v, size_t n, uint64_t k) {
  static const unsigned shift[3] = {21, 10, 0};
  static const unsigned width[3] = {11, 11, 10};
  uint32_t prefix = 0, mask = 0;
  unsigned p;
  for (p = 0; p < 3; p++) {
    uint64_t hist[2048], cum = 0;
    uint32_t dmask = (1u << width[p]) - 1, d = 0;
    size_t i;
    memset(hist, 0, sizeof hist);
    for (i = 0; i < n; i++) {
      uint32_t r = v[i];
      if (r != 0 && (r & mask) == prefix) hist[(r >> shift[p]) & dmask]++;
    }
    while (d < dmask && cum + hist[d] < k) cum += hist[d++];
    assert(cum + hist[d] >= k);
    k -= cum;
    prefix |= d << shift[p];
    mask |= dmask << shift[p];
  }
  return prefix;
}

uint32_t img_heat_scale(const img_frame *f, int heat_norm) {
  size_t i, n, nz = 0;
  uint32_t mx = 0;
  if (!f || !f->reads) return 0;
  n = (size_t)f->width * f->height;
  for (i = 0; i < n; i++) {
    if (f->reads[i]) {
      nz++;
      if (f->reads[i] > mx) mx = f->reads[i];
    }
  }
  if (nz == 0 || heat_norm == IMG_HEAT_MAX) return mx;
  /* nearest rank: the ceil(0.99 nz)-th smallest nonzero value */
  return kth_nonzero(f->reads, n, ((uint64_t)nz * 99 + 99) / 100);
}

void img_png_opts_default(img_png_opts *o) {
  if (!o) return;
  o->mode = IMG_PNG_SHADED;
  o->heat_norm = IMG_HEAT_P99;
  o->legend = 0;
}

/* ------------------------------------------------------------------------ */
/* Shading                                                                  */
/* ------------------------------------------------------------------------ */

/* The shading constants of images.md section 5.  Base grey of a face by its
** axis (x, y, z): unequal, so that the three visible face orientations of
** a voxel stay distinguishable under any light.  AMBIENT + DIFFUSE = 1 is
** the brightest a face gets.  CUE is how much darker the farthest hit is
** than the nearest (0.5: half as bright).  LIGHT_UP and LIGHT_LEFT place
** the light above and left of the camera, as fractions of the distance
** along the view direction. */
static const double SHADE_BASE[3] = {0.82, 1.00, 0.66};
#define SHADE_AMBIENT 0.30
#define SHADE_DIFFUSE 0.70
#define SHADE_UNKNOWN 0.80               /* shade of a hit of unknown face */
#define SHADE_CUE 0.50
#define LIGHT_UP 0.50
#define LIGHT_LEFT 0.35

struct shader {
  double face[6];                        /* shade of each entry face */
  float zmin, zmax;                      /* Z range of the hits */
};

/* Build the per-face shades for the light of camera m (the default camera
** of img_meta_init() when m is NULL) and the Z range of f's hits. */
static void shader_init(struct shader *sh, const img_frame *f, const img_meta *m) {
  img_meta def;
  img_basis b;
  double l[3], len = 0;
  size_t i, n = (size_t)f->width * f->height;
  int k;
  if (!m) {
    img_meta_init(&def);
    m = &def;
  }
  img_camera_basis(m, &b);
  for (k = 0; k < 3; k++) {              /* towards the light */
    l[k] = -b.fwd[k] + LIGHT_UP * b.up[k] - LIGHT_LEFT * b.right[k];
    len += l[k] * l[k];
  }
  len = sqrt(len);
  for (k = 0; k < 6; k++) {
    double lambert = (k & 1 ? 1.0 : -1.0) * l[k >> 1] / len; /* n . l */
    if (lambert < 0) lambert = 0;
    sh->face[k] = SHADE_BASE[k >> 1] * (SHADE_AMBIENT + SHADE_DIFFUSE * lambert);
  }
  sh->zmin = INFINITY;
  sh->zmax = -INFINITY;
  for (i = 0; i < n; i++) {
    float z = f->z[i];
    if (isinf(z)) continue;
    if (z < sh->zmin) sh->zmin = z;
    if (z > sh->zmax) sh->zmax = z;
  }
}

/* Grey level 0..255 of hit pixel i. */
static uint8_t shade(const struct shader *sh, const img_frame *f, size_t i) {
  uint8_t face = f->face[i];
  double s = face <= IMG_FACE_ZMAX ? sh->face[face] : SHADE_UNKNOWN;
  double v;
  if (sh->zmax > sh->zmin)
    s *= 1.0 - SHADE_CUE * ((double)f->z[i] - sh->zmin) / ((double)sh->zmax - sh->zmin);
  v = floor(255.0 * s + 0.5);
  return (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
}

/* ------------------------------------------------------------------------ */
/* Writer                                                                   */
/* ------------------------------------------------------------------------ */

struct png_fail {
  char msg[160];                         /* libpng's message */
  int sys_errno;                         /* errno when it failed */
};

static void on_png_error(png_structp png, png_const_charp msg) {
  struct png_fail *pf = png_get_error_ptr(png);
  pf->sys_errno = errno;
  snprintf(pf->msg, sizeof pf->msg, "%s", msg ? msg : "");
  png_longjmp(png, 1);
}

static void on_png_warning(png_structp png, png_const_charp msg) {
  (void)png;                             /* warnings are not errors; dropped */
  (void)msg;
}

/* Everything a row needs, fixed before the rows are written. */
struct painter {
  const img_frame *f;
  int heat;                              /* heat mode */
  uint32_t scale;                        /* heat: reads painted index 255 */
  uint8_t lut[256][3];                   /* heat: the colormap */
  struct shader sh;                      /* shaded mode */
};

/* Paint image row y (rows past the frame are the legend) into row. */
static void paint_row(const struct painter *p, uint32_t y, uint8_t *row) {
  const img_frame *f = p->f;
  uint32_t x;
  for (x = 0; x < f->width; x++) {
    uint8_t *px = row + 3 * (size_t)x;
    px[0] = IMG_BG_R, px[1] = IMG_BG_G, px[2] = IMG_BG_B;
    if (y >= f->height) {                /* legend */
      if (y >= f->height + IMG_LEGEND_GAP) {
        unsigned idx = f->width > 1 ? (unsigned)((uint64_t)x * 255 / (f->width - 1)) : 255;
        memcpy(px, p->lut[idx], 3);
      }
      continue;
    }
    {
      size_t i = img_index(f, x, y);
      if (p->heat) {
        if (f->reads[i] > 0) memcpy(px, p->lut[img_heat_index(f->reads[i], p->scale)], 3);
      } else if (!isinf(f->z[i])) {
        px[0] = px[1] = px[2] = shade(&p->sh, f, i);
      }
    }
  }
}

/* The text chunks' keys and values.  libpng takes non-const char pointers,
** so they live in writable arrays rather than string literals. */
struct text_buf {
  char k_software[9], k_mode[13], k_norm[18], k_scale[19], k_scene[14];
  char shaded[7], heat[5], p99[4], max[4];
  char software[48];                     /* "octrace <version>" */
  char scale[16];                        /* the heat scale, decimal */
  char scene[IMG_NAME_MAX + 1];          /* copy of the scene name */
};
#define TEXT_BUF_INIT {"Software", "octrace.mode", "octrace.heat.norm", \
  "octrace.heat.scale", "octrace.scene", "shaded", "heat", "p99", "max", "", "", ""}

static void add_text(png_text *t, int *n, char *key, char *value) {
  t[*n].compression = PNG_TEXT_COMPRESSION_NONE;
  t[*n].key = key;
  t[*n].text = value;
  ++*n;
}

/*
** Write the preview.  Steps:
**
**   1. Check the arguments, the options and the frame rules.
**   2. Prepare the painter: the colormap and scale, or the shader.
**   3. Open the atomic file and a libpng write struct on its stream.
**   4. Header and text chunks, then the rows, then the end.  A libpng
**      error longjmps to the cleanup, which removes the temporary.
**   5. Commit: rename the temporary over path.
*/
img_status img_png_write(const char *path, const img_frame *f, const img_meta *m,
                         const img_png_opts *o, img_error *err) {
  img_png_opts opts;
  struct painter *p = NULL;
  struct png_fail pf;
  fmt_afile *af = NULL;
  fmt_error fe;
  fmt_status fs;
  png_structp png = NULL;
  png_infop info = NULL;
  uint8_t *row = NULL;
  png_text text[5];
  struct text_buf txt = TEXT_BUF_INIT;
  int ntext = 0;
  uint32_t rows, y;
  img_status st;

  if (!path || !f) return img_seterr(err, IMG_E_ARG, "NULL argument");  /* 1 */
  if (o) {
    opts = *o;
  } else {
    img_png_opts_default(&opts);
  }
  if (opts.mode != IMG_PNG_SHADED && opts.mode != IMG_PNG_HEAT)
    return img_seterrf(err, IMG_E_ARG, "unknown preview mode %d", opts.mode);
  if (opts.heat_norm != IMG_HEAT_P99 && opts.heat_norm != IMG_HEAT_MAX)
    return img_seterrf(err, IMG_E_ARG, "unknown heat norm %d", opts.heat_norm);
  if ((st = img_frame_check(f, m, err)) != IMG_OK) return st;
  rows = f->height + (opts.mode == IMG_PNG_HEAT && opts.legend
                          ? IMG_LEGEND_GAP + IMG_LEGEND_BAR : 0);

  p = calloc(1, sizeof *p);                                          /* 2 */
  row = malloc((size_t)f->width * 3);
  if (!p || !row) {
    free(p);
    free(row);
    return img_seterr(err, IMG_E_NOMEM, "preview buffers");
  }
  p->f = f;
  p->heat = opts.mode == IMG_PNG_HEAT;
  if (p->heat) {
    unsigned i;
    for (i = 0; i < 256; i++) img_colormap(i, p->lut[i]);
    p->scale = img_heat_scale(f, opts.heat_norm);
  } else {
    shader_init(&p->sh, f, m);
  }

  fs = fmt_afile_open(path, &af, &fe);                               /* 3 */
  if (fs != FMT_OK) {
    free(p);
    free(row);
    return img_from_fmt(err, fs, &fe);
  }
  memset(&pf, 0, sizeof pf);
  png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &pf, on_png_error, on_png_warning);
  if (png) info = png_create_info_struct(png);
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    fmt_afile_free(af);
    free(p);
    free(row);
    return img_seterr(err, IMG_E_NOMEM, "libpng structures");
  }

  if (setjmp(png_jmpbuf(png))) {                                     /* 4 */
    FILE *fp = fmt_afile_stream(af);
    st = fp && ferror(fp) ? IMG_E_IO : IMG_E_PNG;
    errno = pf.sys_errno;
    img_seterr(err, st, pf.msg);
    png_destroy_write_struct(&png, &info);
    fmt_afile_free(af);
    free(p);
    free(row);
    return st;
  }
  png_init_io(png, fmt_afile_stream(af));
  png_set_IHDR(png, info, f->width, rows, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  memset(text, 0, sizeof text);
  snprintf(txt.software, sizeof txt.software, "octrace %s", OCTRACE_VERSION);
  add_text(text, &ntext, txt.k_software, txt.software);
  add_text(text, &ntext, txt.k_mode, p->heat ? txt.heat : txt.shaded);
  if (p->heat) {
    snprintf(txt.scale, sizeof txt.scale, "%u", (unsigned)p->scale);
    add_text(text, &ntext, txt.k_norm, opts.heat_norm == IMG_HEAT_MAX ? txt.max : txt.p99);
    add_text(text, &ntext, txt.k_scale, txt.scale);
  }
  if (m && m->scene[0]) {
    memcpy(txt.scene, m->scene, sizeof txt.scene);
    add_text(text, &ntext, txt.k_scene, txt.scene);
  }
  png_set_text(png, info, text, ntext);
  png_write_info(png, info);
  for (y = 0; y < rows; y++) {
    paint_row(p, y, row);
    png_write_row(png, row);
  }
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  free(p);
  free(row);

  fs = fmt_afile_commit(af, &fe);                                    /* 5 */
  fmt_afile_free(af);
  if (fs != FMT_OK) return img_from_fmt(err, fs, &fe);
  return IMG_OK;
}
