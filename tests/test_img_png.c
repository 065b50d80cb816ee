/*
** test_img_png.c: the PNG previews of the image module (img.h part 5),
** read back with libpng.
**
**   1. Shaded mode: the size, every miss pixel exactly the background,
**      every hit pixel a grey (never the background) equal to the rule of
**      images.md section 5 computed here from the spec (own camera basis,
**      light and depth cue), nearer hits of one face brighter, the three
**      visible face orientations different; no metadata and unknown faces
**      (a frame read back from an EXR) shade too.
**   2. Heat mode, maximum norm: each pixel's colour is the colormap entry
**      min(255, floor(256 r / max)) computed here; 0 reads are the
**      background; more reads never give a lower colour index and clearly
**      more reads give a higher one; the text chunks carry mode, norm and
**      scale.
**   3. Heat mode, 99th percentile: img_heat_scale() against a sort-based
**      nearest-rank reference on random frames (values with high bits,
**      duplicates, zeros), the scale in the file, outliers clamped to the
**      top colour; the all-zero frame.
**   4. The legend strip: its height, gap and colours.
**   5. The colormap: viridis's end points, small steps, green rising.
*/
#include "img_test.h"

#include <png.h>
#include <setjmp.h>

/* ---- reading a PNG back ---------------------------------------------- */

struct png_back {
  uint32_t w, h;
  uint8_t *rgb;                          /* w*h*3 bytes, row 0 first */
  char mode[16], norm[16], scene[300];   /* text chunks ("" when absent) */
  long scale;                            /* octrace.heat.scale, or -1 */
};

static int read_png(const char *path, struct png_back *b) {
  FILE *fp = fopen(path, "rb");
  png_structp png = NULL;
  png_infop info = NULL;
  png_bytepp rows;
  png_textp text = NULL;
  int ok = 0, nt = 0, k;
  uint32_t y;
  memset(b, 0, sizeof *b);
  b->scale = -1;
  if (!fp) return 0;
  png = png_create_read_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
  if (png) info = png_create_info_struct(png);
  if (!png || !info) goto out;
  if (setjmp(png_jmpbuf(png))) goto out;
  png_init_io(png, fp);
  png_read_png(png, info, PNG_TRANSFORM_IDENTITY, NULL);
  if (png_get_color_type(png, info) != PNG_COLOR_TYPE_RGB || png_get_bit_depth(png, info) != 8)
    goto out;
  b->w = png_get_image_width(png, info);
  b->h = png_get_image_height(png, info);
  b->rgb = malloc((size_t)b->w * b->h * 3);
  if (!b->rgb) goto out;
  rows = png_get_rows(png, info);
  for (y = 0; y < b->h; y++) memcpy(b->rgb + (size_t)y * b->w * 3, rows[y], (size_t)b->w * 3);
  png_get_text(png, info, &text, &nt);
  for (k = 0; k < nt; k++) {
    if (strcmp(text[k].key, "octrace.mode") == 0) snprintf(b->mode, sizeof b->mode, "%s", text[k].text);
    if (strcmp(text[k].key, "octrace.heat.norm") == 0) snprintf(b->norm, sizeof b->norm, "%s", text[k].text);
    if (strcmp(text[k].key, "octrace.scene") == 0) snprintf(b->scene, sizeof b->scene, "%s", text[k].text);
    if (strcmp(text[k].key, "octrace.heat.scale") == 0) b->scale = strtol(text[k].text, NULL, 10);
  }
  ok = 1;
out:
  png_destroy_read_struct(&png, &info, NULL);
  fclose(fp);
  return ok;
}

static const uint8_t *px(const struct png_back *b, uint32_t x, uint32_t y) {
  return b->rgb + ((size_t)y * b->w + x) * 3;
}

static int is_bg(const uint8_t *p) {
  return p[0] == IMG_BG_R && p[1] == IMG_BG_G && p[2] == IMG_BG_B;
}

/* The first colormap index with exactly this colour, or -1. */
static int cmap_lookup(const uint8_t *p) {
  int i;
  for (i = 0; i < 256; i++) {
    uint8_t c[3];
    img_colormap((unsigned)i, c);
    if (memcmp(c, p, 3) == 0) return i;
  }
  return -1;
}

/* ---- 1. shaded --------------------------------------------------------- */

static void vnorm(double v[3]) {
  double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  v[0] /= l, v[1] /= l, v[2] /= l;
}

/* images.md section 5, from the spec: the grey of hit pixel i. */
static int spec_grey(const img_frame *f, const img_meta *m, size_t i, float zmin, float zmax) {
  static const double base[3] = {0.82, 1.00, 0.66};
  double fwd[3], right[3], up[3], l[3], s, v;
  int k, face = f->face[i];
  for (k = 0; k < 3; k++) fwd[k] = m->target[k] - m->eye[k];
  vnorm(fwd);
  right[0] = fwd[1] * m->up[2] - fwd[2] * m->up[1];
  right[1] = fwd[2] * m->up[0] - fwd[0] * m->up[2];
  right[2] = fwd[0] * m->up[1] - fwd[1] * m->up[0];
  vnorm(right);
  up[0] = right[1] * fwd[2] - right[2] * fwd[1];
  up[1] = right[2] * fwd[0] - right[0] * fwd[2];
  up[2] = right[0] * fwd[1] - right[1] * fwd[0];
  for (k = 0; k < 3; k++) l[k] = -fwd[k] + 0.5 * up[k] - 0.35 * right[k];
  vnorm(l);
  if (face <= 5) {
    double lambert = (face % 2 ? 1.0 : -1.0) * l[face / 2];
    s = base[face / 2] * (0.30 + 0.70 * (lambert > 0 ? lambert : 0));
  } else {
    s = 0.80;
  }
  if (zmax > zmin) s *= 1.0 - 0.5 * ((double)f->z[i] - zmin) / ((double)zmax - zmin);
  v = floor(255.0 * s + 0.5);
  return (int)v;
}

static void check_shaded(const char *name, const img_frame *f, const img_meta *m) {
  struct png_back b;
  img_error err;
  char line[256];
  float zmin = INFINITY, zmax = -INFINITY;
  size_t i, n = (size_t)f->width * f->height, bad_bg = 0, bad_grey = 0;
  img_meta def;
  if (!T_EQ_INT(img_png_write(it_path(name), f, m, NULL, &err), IMG_OK)) {
    fprintf(stderr, "  %s: %s\n", name, img_error_format(&err, line, sizeof line));
    return;
  }
  if (!T_CHECK(read_png(it_path(name), &b))) return;
  T_EQ_U64(b.w, f->width);
  T_EQ_U64(b.h, f->height);
  T_CHECK(strcmp(b.mode, "shaded") == 0);
  T_EQ_INT(b.scale, -1);
  if (m) T_CHECK(strcmp(b.scene, m->scene) == 0);
  if (!m) {
    img_meta_init(&def);
    m = &def;
  }
  for (i = 0; i < n; i++) {
    if (isinf(f->z[i])) continue;
    if (f->z[i] < zmin) zmin = f->z[i];
    if (f->z[i] > zmax) zmax = f->z[i];
  }
  if (b.w == f->width && b.h == f->height) {
    for (i = 0; i < n; i++) {
      const uint8_t *p = b.rgb + 3 * i;
      if (isinf(f->z[i])) {
        bad_bg += !is_bg(p);
      } else {
        int want = spec_grey(f, m, i, zmin, zmax);
        bad_grey += is_bg(p) || p[0] != p[1] || p[1] != p[2] || abs((int)p[0] - want) > 1;
      }
    }
  }
  T_EQ_U64(bad_bg, 0);
  T_EQ_U64(bad_grey, 0);
  free(b.rgb);
}

static void test_shaded(void) {
  img_meta m;
  img_frame *f, *g = NULL;
  struct png_back b;
  uint32_t x;

  it_meta(&m);
  f = it_frame(37, 23, &m);
  check_shaded("shaded.png", f, &m);
  check_shaded("shaded_nometa.png", f, NULL);

  /* a frame read back from an EXR: unknown faces */
  T_EQ_INT(img_exr_write(it_path("shaded.exr"), f, &m, NULL), IMG_OK);
  T_EQ_INT(img_exr_read(it_path("shaded.exr"), &g, NULL, NULL), IMG_OK);
  if (T_CHECK(g != NULL)) check_shaded("shaded_unknown.png", g, &m);
  img_frame_free(g);
  img_frame_free(f);

  /* ordering, independent of the constants: a 16x3 frame looking down -z
  ** (eye at +z): row 0 faces ZMAX at growing Z, row 1 the three faces the
  ** camera can see at equal Z, row 2 misses */
  img_meta_init(&m);
  m.eye[2] = 10.0;
  m.up[0] = 0.2;
  m.depth = 8;
  T_EQ_INT(img_frame_create(16, 3, &f), IMG_OK);
  for (x = 0; x < 16; x++) {
    f->z[x] = 1.0f + (float)x;
    f->hit_x[x] = f->hit_y[x] = f->hit_z[x] = x;
    f->face[x] = IMG_FACE_ZMAX;
  }
  for (x = 0; x < 3; x++) {
    size_t i = img_index(f, x, 1);
    f->z[i] = 5.0f;
    f->hit_x[i] = f->hit_y[i] = f->hit_z[i] = 1;
    f->face[i] = (uint8_t)(x == 0 ? IMG_FACE_ZMAX : x == 1 ? IMG_FACE_XMAX : IMG_FACE_YMAX);
  }
  T_EQ_INT(img_png_write(it_path("order.png"), f, &m, NULL, NULL), IMG_OK);
  if (T_CHECK(read_png(it_path("order.png"), &b))) {
    for (x = 1; x < 16; x++) T_CHECK(px(&b, x, 0)[0] <= px(&b, x - 1, 0)[0]);
    T_CHECK(px(&b, 15, 0)[0] < px(&b, 0, 0)[0]);
    T_CHECK(px(&b, 0, 1)[0] != px(&b, 1, 1)[0]);
    T_CHECK(px(&b, 1, 1)[0] != px(&b, 2, 1)[0]);
    T_CHECK(px(&b, 0, 1)[0] != px(&b, 2, 1)[0]);
    for (x = 0; x < 16; x++) T_CHECK(is_bg(px(&b, x, 2)));
    free(b.rgb);
  }
  img_frame_free(f);
}

/* ---- 2. heat map, max norm --------------------------------------------- */

static void test_heat_max(void) {
  img_meta m;
  img_frame *f;
  img_png_opts o;
  struct png_back b;
  uint32_t mx = 0;
  size_t i, j, n, bad = 0, down = 0, flat = 0;

  it_meta(&m);
  f = it_frame(37, 23, &m);
  n = (size_t)f->width * f->height;
  for (i = 0; i < n; i++) {
    f->reads[i] = i % 7 == 0 ? 0 : (uint32_t)(i * 13 + 5);
    if (f->reads[i] > mx) mx = f->reads[i];
  }
  T_EQ_U64(img_heat_scale(f, IMG_HEAT_MAX), mx);
  img_png_opts_default(&o);
  o.mode = IMG_PNG_HEAT;
  o.heat_norm = IMG_HEAT_MAX;
  T_EQ_INT(img_png_write(it_path("heat_max.png"), f, &m, &o, NULL), IMG_OK);
  if (!T_CHECK(read_png(it_path("heat_max.png"), &b))) goto out;
  T_EQ_U64(b.w, 37);
  T_EQ_U64(b.h, 23);
  T_CHECK(strcmp(b.mode, "heat") == 0);
  T_CHECK(strcmp(b.norm, "max") == 0);
  T_EQ_INT(b.scale, mx);
  for (i = 0; i < n; i++) {
    const uint8_t *p = b.rgb + 3 * i;
    if (f->reads[i] == 0) {
      bad += !is_bg(p);                  /* hits and misses alike */
    } else {
      uint64_t want = (uint64_t)f->reads[i] * 256 / mx;
      uint8_t c[3];
      img_colormap(want > 255 ? 255 : (unsigned)want, c);
      bad += memcmp(c, p, 3) != 0;
    }
  }
  T_EQ_U64(bad, 0);

  /* direction: more reads never a lower index; two bins more, a higher one */
  for (i = 0; i < n; i += 5) {
    for (j = 0; j < n; j += 3) {
      int ci, cj;
      if (f->reads[i] == 0 || f->reads[j] <= f->reads[i]) continue;
      ci = cmap_lookup(b.rgb + 3 * i);
      cj = cmap_lookup(b.rgb + 3 * j);
      down += ci < 0 || cj < 0 || cj < ci;
      if ((uint64_t)f->reads[j] >= (uint64_t)f->reads[i] + mx / 128 + 1) flat += cj <= ci;
    }
  }
  T_EQ_U64(down, 0);
  T_EQ_U64(flat, 0);
  for (i = 0; i < n; i++) {
    if (f->reads[i] == mx) T_EQ_INT(cmap_lookup(b.rgb + 3 * i), 255);
    if (f->reads[i] == 18) T_EQ_INT(cmap_lookup(b.rgb + 3 * i), 0); /* i = 1 */
  }
  free(b.rgb);
out:
  img_frame_free(f);
}

/* ---- 3. heat map, 99th percentile -------------------------------------- */

static int cmp_u32(const void *a, const void *b) {
  uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
  return x < y ? -1 : x > y;
}

/* Nearest-rank percentile of the nonzero reads, by sorting. */
static uint32_t ref_p99(const img_frame *f) {
  size_t i, n = (size_t)f->width * f->height, nz = 0, k;
  uint32_t *v = malloc(n * sizeof *v), r;
  for (i = 0; i < n; i++) {
    if (f->reads[i]) v[nz++] = f->reads[i];
  }
  if (nz == 0) {
    free(v);
    return 0;
  }
  qsort(v, nz, sizeof *v, cmp_u32);
  k = (size_t)ceil(0.99 * (double)nz); /* 1-based rank */
  if (k < 1) k = 1;
  r = v[k - 1];
  free(v);
  return r;
}

static void test_heat_p99(void) {
  img_meta m;
  img_frame *f;
  img_png_opts o;
  struct png_back b;
  uint32_t scale, trial;
  size_t i, n, bad = 0;

  /* property test of the selection against the sort */
  for (trial = 0; trial < 400; trial++) {
    uint32_t w = 1 + (uint32_t)t_randn(60), h = 1 + (uint32_t)t_randn(4), mx = 0;
    T_EQ_INT(img_frame_create(w, h, &f), IMG_OK);
    for (i = 0; i < (size_t)w * h; i++) {
      uint64_t r = t_rand64();
      switch (r % 6) {
      case 0: f->reads[i] = 0; break;
      case 1: f->reads[i] = (uint32_t)(r >> 32); break;            /* high bits */
      case 2: f->reads[i] = 0x80000000u | (uint32_t)(r >> 40); break;
      case 3: f->reads[i] = 1000; break;                           /* duplicates */
      default: f->reads[i] = (uint32_t)(r >> 50); break;
      }
      if (f->reads[i] > mx) mx = f->reads[i];
    }
    T_EQ_U64(img_heat_scale(f, IMG_HEAT_P99), ref_p99(f));
    T_EQ_U64(img_heat_scale(f, IMG_HEAT_MAX), mx);
    img_frame_free(f);
  }

  /* a frame with a few expensive outliers */
  it_meta(&m);
  f = it_frame(50, 40, &m);
  n = (size_t)f->width * f->height;
  for (i = 0; i < n; i++) f->reads[i] = i % 11 == 0 ? 0 : 1 + (uint32_t)t_randn(1000);
  for (i = 0; i < 10; i++) f->reads[i * 97 + 1] = 1000000 + (uint32_t)i;
  scale = img_heat_scale(f, IMG_HEAT_P99);
  T_EQ_U64(scale, ref_p99(f));
  T_CHECK(scale < 1000000);
  img_png_opts_default(&o);
  o.mode = IMG_PNG_HEAT;
  T_EQ_INT(o.heat_norm, IMG_HEAT_P99);   /* the default */
  T_EQ_INT(img_png_write(it_path("heat_p99.png"), f, &m, &o, NULL), IMG_OK);
  if (T_CHECK(read_png(it_path("heat_p99.png"), &b))) {
    T_CHECK(strcmp(b.norm, "p99") == 0);
    T_EQ_INT(b.scale, scale);
    for (i = 0; i < n; i++) {
      const uint8_t *p = b.rgb + 3 * i;
      uint64_t want = (uint64_t)f->reads[i] * 256 / scale;
      uint8_t c[3];
      img_colormap(want > 255 ? 255 : (unsigned)want, c);
      if (f->reads[i] == 0) bad += !is_bg(p);
      else if (f->reads[i] >= scale) bad += cmap_lookup(p) != 255; /* clamped */
      else bad += memcmp(c, p, 3) != 0;
    }
    T_EQ_U64(bad, 0);
    free(b.rgb);
  }
  img_frame_free(f);

  /* no reads at all: scale 0, all background */
  T_EQ_INT(img_frame_create(7, 3, &f), IMG_OK);
  T_EQ_U64(img_heat_scale(f, IMG_HEAT_P99), 0);
  T_EQ_U64(img_heat_scale(f, IMG_HEAT_MAX), 0);
  T_EQ_INT(img_png_write(it_path("heat_zero.png"), f, NULL, &o, NULL), IMG_OK);
  if (T_CHECK(read_png(it_path("heat_zero.png"), &b))) {
    T_EQ_INT(b.scale, 0);
    bad = 0;
    for (i = 0; i < 21; i++) bad += !is_bg(b.rgb + 3 * i);
    T_EQ_U64(bad, 0);
    free(b.rgb);
  }
  img_frame_free(f);
}

/* ---- 4. legend ------------------------------------------------------- */

static void test_legend(void) {
  img_meta m;
  img_frame *f;
  img_png_opts o;
  struct png_back b;
  uint32_t x, y;
  size_t bad = 0;
  it_meta(&m);
  f = it_frame(37, 23, &m);
  img_png_opts_default(&o);
  o.mode = IMG_PNG_HEAT;
  o.legend = 1;
  T_EQ_INT(img_png_write(it_path("legend.png"), f, &m, &o, NULL), IMG_OK);
  if (T_CHECK(read_png(it_path("legend.png"), &b))) {
    T_EQ_U64(b.h, 23 + IMG_LEGEND_GAP + IMG_LEGEND_BAR);
    T_EQ_U64(b.w, 37);
    if (b.h == 23 + IMG_LEGEND_GAP + IMG_LEGEND_BAR) {
      for (y = 23; y < b.h; y++) {
        for (x = 0; x < 37; x++) {
          uint8_t c[3];
          img_colormap(x * 255 / 36, c);
          bad += y < 23 + IMG_LEGEND_GAP ? !is_bg(px(&b, x, y)) : memcmp(c, px(&b, x, y), 3) != 0;
        }
      }
      T_EQ_INT(cmap_lookup(px(&b, 0, b.h - 1)), 0);
      T_EQ_INT(cmap_lookup(px(&b, 36, b.h - 1)), 255);
    }
    T_EQ_U64(bad, 0);
    free(b.rgb);
  }
  /* shaded previews have no legend */
  o.mode = IMG_PNG_SHADED;
  T_EQ_INT(img_png_write(it_path("nolegend.png"), f, &m, &o, NULL), IMG_OK);
  if (T_CHECK(read_png(it_path("nolegend.png"), &b))) {
    T_EQ_U64(b.h, 23);
    free(b.rgb);
  }
  img_frame_free(f);
}

/* ---- 5. colormap ------------------------------------------------------ */

static void test_colormap(void) {
  uint8_t c[3], prev[3];
  unsigned i;
  int k, bigstep = 0, greendown = 0;
  img_colormap(0, c);
  T_CHECK(c[0] == 68 && c[1] == 1 && c[2] == 84);
  img_colormap(255, c);
  T_CHECK(c[0] == 253 && c[1] == 231 && c[2] == 37);
  img_colormap(1000, prev);              /* clamps to 255 */
  T_CHECK(memcmp(c, prev, 3) == 0);
  img_colormap(0, prev);
  for (i = 1; i < 256; i++) {
    img_colormap(i, c);
    for (k = 0; k < 3; k++) bigstep += abs((int)c[k] - (int)prev[k]) > 4;
    greendown += c[1] < prev[1];
    memcpy(prev, c, 3);
  }
  T_EQ_INT(bigstep, 0);
  T_EQ_INT(greendown, 0);
  T_EQ_U64(img_heat_index(1, 1), 255);
  T_EQ_U64(img_heat_index(3, 1000), 0);
  T_EQ_U64(img_heat_index(4, 1000), 1);
  T_EQ_U64(img_heat_index(999, 1000), 255);
  T_EQ_U64(img_heat_index(0xFFFFFFFFu, 0xFFFFFFFFu), 255);
  T_EQ_U64(img_heat_index(0x7FFFFFFFu, 0xFFFFFFFFu), 127);
}

int main(void) {
  it_setup("test_img_png");
  test_shaded();
  test_heat_max();
  test_heat_p99();
  test_legend();
  test_colormap();
  return it_done();
}
