/*
** test_img_exr.c: the EXR writer and reader of the image module (img.h
** part 4) and the camera matrices they store (part 3).
**
**   1. Round trips: synthetic frames of odd sizes (37x23, 1x1, 1xN, Nx1,
**      heights at and around the 16-line chunk size), perspective and
**      orthographic, extreme values (Z = 0 and FLT_MAX, reads and units at
**      their limits, IMG_UNIT_NONE, 255-byte scene names); every channel
**      compared bit for bit, every metadata field exactly, faces derived
**      as documented.
**   2. The header as OpenEXR sees it, read with the C API directly (not
**      through img_exr_read): one scanline part, ZIP, increasing y, the
**      windows, exactly the six channels with their types, pixel aspect,
**      screen window, the two matrices, and every octrace attribute with
**      its type and value.
**   3. The camera matrices against an independent model: rays generated
**      through pixel centres the naive way (eye + basis vectors) must
**      project back to those pixel centres through worldToNDC, and
**      worldToCamera must put the eye at the origin and the target on +z.
**   4. Rejections: a missing file, a file that is not an EXR, truncated and
**      corrupted copies of a good file, copies whose data window claims
**      more pixels than the file can hold, and EXR files written here with
**      the C API that break one rule each (a channel missing or of the
**      wrong type, an attribute missing or of the wrong type, an unknown
**      version or projection, an out-of-range depth, a pixel breaking the
**      frame rules, a unit beyond the unit count).  The same builder with
**      no fault, no compression and an extra channel must read back, so
**      the faults, not the builder, cause the rejections.
*/
#include "img_test.h"

#include <float.h>
#include <openexr.h>

/* OpenEXR's default error handler prints; these tests read its messages
** through img_error instead. */
static void quiet(exr_const_context_t c, exr_result_t code, const char *msg) {
  (void)c;
  (void)code;
  (void)msg;
}

static int same_bits(const void *a, const void *b, size_t n) { return memcmp(a, b, n) == 0; }

/* Compare two frames channel by channel; faces of b are the reader's. */
static void check_same(const img_frame *a, const img_frame *b) {
  size_t n, i, bad_face = 0;
  if (!T_CHECK(b != NULL)) return;
  T_EQ_U64(b->width, a->width);
  T_EQ_U64(b->height, a->height);
  if (a->width != b->width || a->height != b->height) return;
  n = (size_t)a->width * a->height;
  T_CHECK(same_bits(a->z, b->z, 4 * n));
  T_CHECK(same_bits(a->hit_x, b->hit_x, 4 * n));
  T_CHECK(same_bits(a->hit_y, b->hit_y, 4 * n));
  T_CHECK(same_bits(a->hit_z, b->hit_z, 4 * n));
  T_CHECK(same_bits(a->reads, b->reads, 4 * n));
  T_CHECK(same_bits(a->unit, b->unit, 4 * n));
  for (i = 0; i < n; i++) {
    uint8_t want = a->face[i] == IMG_FACE_NONE ? IMG_FACE_NONE : IMG_FACE_UNKNOWN;
    if (b->face[i] != want) bad_face++;
  }
  T_EQ_U64(bad_face, 0);
}

static void check_meta(const img_meta *a, const img_meta *b) {
  int k;
  for (k = 0; k < 3; k++) {
    T_CHECK(a->eye[k] == b->eye[k]);
    T_CHECK(a->target[k] == b->target[k]);
    T_CHECK(a->up[k] == b->up[k]);
  }
  T_CHECK(a->fov == b->fov);
  T_EQ_INT(b->projection, a->projection);
  T_CHECK(strcmp(a->scene, b->scene) == 0);
  T_EQ_INT(b->depth, a->depth);
  T_EQ_INT(b->tile, a->tile);
  T_EQ_INT(b->units, a->units);
  T_CHECK(strcmp(a->traversal, b->traversal) == 0);
  T_CHECK(strcmp(a->precision, b->precision) == 0);
}

/* Write f, m to name, read back, compare. */
static void round_trip(const char *name, const img_frame *f, const img_meta *m) {
  img_frame *g = NULL;
  img_meta back;
  img_error err;
  char line[256];
  const char *p = it_path(name);
  img_status st = img_exr_write(p, f, m, &err);
  if (!T_EQ_INT(st, IMG_OK)) {
    fprintf(stderr, "  write %s: %s\n", name, img_error_format(&err, line, sizeof line));
    return;
  }
  memset(&back, 0x55, sizeof back);
  st = img_exr_read(p, &g, &back, &err);
  if (!T_EQ_INT(st, IMG_OK)) {
    fprintf(stderr, "  read %s: %s\n", name, img_error_format(&err, line, sizeof line));
    return;
  }
  check_same(f, g);
  check_meta(m, &back);
  img_frame_free(g);
}

/* ---- 1. round trips -------------------------------------------------- */

static void test_round_trips(void) {
  static const uint32_t sizes[][2] = {
    {37, 23}, {1, 1}, {1, 40}, {53, 1}, {16, 16}, {5, 17}, {7, 32}, {9, 33}, {64, 15}};
  img_meta m;
  size_t s;
  it_meta(&m);
  for (s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
    img_frame *f = it_frame(sizes[s][0], sizes[s][1], &m);
    char name[64];
    snprintf(name, sizeof name, "rt_%ux%u.exr", sizes[s][0], sizes[s][1]);
    round_trip(name, f, &m);
    img_frame_free(f);
  }

  /* orthographic, other strings, all misses */
  {
    img_frame *f = NULL;
    it_meta(&m);
    m.projection = IMG_PROJ_ORTHO;
    m.fov = 3.75;
    m.scene[0] = 0;
    snprintf(m.traversal, sizeof m.traversal, "ordered");
    snprintf(m.precision, sizeof m.precision, "double");
    T_EQ_INT(img_frame_create(37, 23, &f), IMG_OK);
    round_trip("ortho_empty.exr", f, &m);
    img_frame_free(f);
  }

  /* octant assignment: no pixel has a single unit */
  {
    img_frame *f;
    size_t i;
    it_meta(&m);
    f = it_frame(23, 37, &m);
    for (i = 0; i < (size_t)23 * 37; i++) f->unit[i] = IMG_UNIT_NONE;
    T_EQ_INT(img_frame_check(f, &m, NULL), IMG_OK);
    round_trip("octant.exr", f, &m);
    f->unit[5] = (uint32_t)m.units;      /* but a unit number must be < K */
    T_EQ_INT(img_frame_check(f, &m, NULL), IMG_E_ARG);
    img_frame_free(f);
  }

  /* extreme values and longest strings */
  {
    img_frame *f;
    size_t i, n;
    it_meta(&m);
    m.depth = 21;
    m.units = 65535;
    m.tile = 40;
    memset(m.scene, 'S', IMG_NAME_MAX);
    m.scene[IMG_NAME_MAX] = 0;
    memset(m.traversal, 't', IMG_WORD_MAX);
    m.traversal[IMG_WORD_MAX] = 0;
    memset(m.precision, 'p', IMG_WORD_MAX);
    m.precision[IMG_WORD_MAX] = 0;
    m.eye[0] = -1e6, m.eye[1] = 5e-324, m.eye[2] = 0.1;
    m.fov = 179.999;
    f = it_frame(19, 21, &m);
    n = (size_t)f->width * f->height;
    for (i = 0; i < n; i += 3) {
      f->z[i] = i % 2 ? FLT_MAX : 0.0f;
      f->hit_x[i] = f->hit_y[i] = f->hit_z[i] = (1u << 21) - 1;
      f->face[i] = (uint8_t)(i % 6);
      f->reads[i] = 0xFFFFFFFFu;
      f->unit[i] = 65534;
    }
    f->z[1] = 1e-45f;                    /* a denormal */
    f->hit_x[1] = f->hit_y[1] = f->hit_z[1] = 0;
    f->face[1] = IMG_FACE_UNKNOWN;
    round_trip("extreme.exr", f, &m);
    img_frame_free(f);
  }
}

/* ---- 2. the header, read with the C API -------------------------------- */

static void test_header(void) {
  img_meta m;
  img_frame *f;
  const char *p = it_path("header.exr");
  exr_context_initializer_t ini = EXR_DEFAULT_CONTEXT_INITIALIZER;
  exr_context_t c = NULL;
  float w2c[16], w2n[16], sww, fv;
  int count = 0, k;
  exr_storage_t storage;
  exr_compression_t comp;
  exr_lineorder_t lo;
  exr_attr_box2i_t dw, dispw;
  exr_attr_v2f_t swc;
  const exr_attr_chlist_t *chl = NULL;
  exr_attr_m44f_t mat;
  const exr_attribute_t *a;
  static const char *names[6] = {"Z", "hit.x", "hit.y", "hit.z", "reads", "unit"};
  static const struct {
    const char *name;
    exr_attribute_type_t type;
  } attrs[] = {
    {"octrace.version", EXR_ATTR_INT},    {"octrace.eye", EXR_ATTR_V3D},
    {"octrace.target", EXR_ATTR_V3D},     {"octrace.up", EXR_ATTR_V3D},
    {"octrace.fov", EXR_ATTR_DOUBLE},     {"octrace.projection", EXR_ATTR_STRING},
    {"octrace.scene", EXR_ATTR_STRING},   {"octrace.depth", EXR_ATTR_INT},
    {"octrace.tile", EXR_ATTR_INT},       {"octrace.units", EXR_ATTR_INT},
    {"octrace.traversal", EXR_ATTR_STRING}, {"octrace.precision", EXR_ATTR_STRING},
    {"worldToCamera", EXR_ATTR_M44F},     {"worldToNDC", EXR_ATTR_M44F},
  };

  it_meta(&m);
  f = it_frame(37, 23, &m);
  if (!T_EQ_INT(img_exr_write(p, f, &m, NULL), IMG_OK)) goto out;
  T_EQ_INT(img_camera_matrices(&m, 37, 23, w2c, w2n, &sww, NULL), IMG_OK);

  ini.error_handler_fn = quiet;
  if (!T_EQ_INT(exr_start_read(&c, p, &ini), EXR_ERR_SUCCESS)) goto out;
  T_EQ_INT(exr_get_count(c, &count), EXR_ERR_SUCCESS);
  T_EQ_INT(count, 1);
  T_EQ_INT(exr_get_storage(c, 0, &storage), EXR_ERR_SUCCESS);
  T_EQ_INT(storage, EXR_STORAGE_SCANLINE);
  T_EQ_INT(exr_get_compression(c, 0, &comp), EXR_ERR_SUCCESS);
  T_EQ_INT(comp, EXR_COMPRESSION_ZIP);
  T_EQ_INT(exr_get_lineorder(c, 0, &lo), EXR_ERR_SUCCESS);
  T_EQ_INT(lo, EXR_LINEORDER_INCREASING_Y);
  T_EQ_INT(exr_get_data_window(c, 0, &dw), EXR_ERR_SUCCESS);
  T_EQ_INT(exr_get_display_window(c, 0, &dispw), EXR_ERR_SUCCESS);
  T_CHECK(dw.min.x == 0 && dw.min.y == 0 && dw.max.x == 36 && dw.max.y == 22);
  T_CHECK(memcmp(&dw, &dispw, sizeof dw) == 0);
  T_EQ_INT(exr_get_pixel_aspect_ratio(c, 0, &fv), EXR_ERR_SUCCESS);
  T_CHECK(fv == 1.0f);
  T_EQ_INT(exr_get_screen_window_center(c, 0, &swc), EXR_ERR_SUCCESS);
  T_CHECK(swc.x == 0.0f && swc.y == 0.0f);
  T_EQ_INT(exr_get_screen_window_width(c, 0, &fv), EXR_ERR_SUCCESS);
  /* perspective: 2 * aspect * tan(fov / 2) */
  T_CHECK(fabs(fv - 2.0 * 37.0 / 23.0 * tan(47.5 * M_PI / 360.0)) < 1e-5);
  T_CHECK(fv == sww);

  T_EQ_INT(exr_get_channels(c, 0, &chl), EXR_ERR_SUCCESS);
  if (T_CHECK(chl && chl->num_channels == 6)) {
    for (k = 0; k < 6; k++) {
      T_CHECK(strcmp(chl->entries[k].name.str, names[k]) == 0);
      T_EQ_INT(chl->entries[k].pixel_type, k == 0 ? EXR_PIXEL_FLOAT : EXR_PIXEL_UINT);
      T_CHECK(chl->entries[k].x_sampling == 1 && chl->entries[k].y_sampling == 1);
    }
  }

  for (k = 0; k < (int)(sizeof attrs / sizeof attrs[0]); k++) {
    a = NULL;
    if (T_EQ_INT(exr_get_attribute_by_name(c, 0, attrs[k].name, &a), EXR_ERR_SUCCESS) &&
        T_CHECK(a != NULL))
      T_EQ_INT(a->type, attrs[k].type);
  }
  T_EQ_INT(exr_attr_get_m44f(c, 0, "worldToCamera", &mat), EXR_ERR_SUCCESS);
  T_CHECK(memcmp(mat.m, w2c, sizeof w2c) == 0);
  T_EQ_INT(exr_attr_get_m44f(c, 0, "worldToNDC", &mat), EXR_ERR_SUCCESS);
  T_CHECK(memcmp(mat.m, w2n, sizeof w2n) == 0);
  {
    int32_t v = 0, len = 0;
    const char *s = NULL;
    exr_attr_v3d_t e;
    double d = 0;
    T_EQ_INT(exr_attr_get_int(c, 0, "octrace.version", &v), EXR_ERR_SUCCESS);
    T_EQ_INT(v, IMG_FORMAT_VERSION);
    T_EQ_INT(exr_attr_get_int(c, 0, "octrace.depth", &v), EXR_ERR_SUCCESS);
    T_EQ_INT(v, 10);
    T_EQ_INT(exr_attr_get_int(c, 0, "octrace.tile", &v), EXR_ERR_SUCCESS);
    T_EQ_INT(v, 10);
    T_EQ_INT(exr_attr_get_int(c, 0, "octrace.units", &v), EXR_ERR_SUCCESS);
    T_EQ_INT(v, 6);
    T_EQ_INT(exr_attr_get_double(c, 0, "octrace.fov", &d), EXR_ERR_SUCCESS);
    T_CHECK(d == 47.5);
    T_EQ_INT(exr_attr_get_v3d(c, 0, "octrace.eye", &e), EXR_ERR_SUCCESS);
    T_CHECK(e.x == 1.25 && e.y == -3.5 && e.z == 7.0);
    T_EQ_INT(exr_attr_get_v3d(c, 0, "octrace.target", &e), EXR_ERR_SUCCESS);
    T_CHECK(e.x == 0.5 && e.y == 0.25 && e.z == 0.125);
    T_EQ_INT(exr_attr_get_v3d(c, 0, "octrace.up", &e), EXR_ERR_SUCCESS);
    T_CHECK(e.x == 0.1 && e.y == 1.0 && e.z == -0.2);
    T_EQ_INT(exr_attr_get_string(c, 0, "octrace.projection", &len, &s), EXR_ERR_SUCCESS);
    T_CHECK(s && len == 11 && memcmp(s, "perspective", 11) == 0);
    T_EQ_INT(exr_attr_get_string(c, 0, "octrace.traversal", &len, &s), EXR_ERR_SUCCESS);
    T_CHECK(s && len == 12 && memcmp(s, "shortstack:4", 12) == 0);
    T_EQ_INT(exr_attr_get_string(c, 0, "octrace.precision", &len, &s), EXR_ERR_SUCCESS);
    T_CHECK(s && len == 5 && memcmp(s, "fixed", 5) == 0);
    T_EQ_INT(exr_attr_get_string(c, 0, "octrace.scene", &len, &s), EXR_ERR_SUCCESS);
    T_CHECK(s && (size_t)len == strlen(m.scene) && memcmp(s, m.scene, (size_t)len) == 0);
  }
  exr_finish(&c);

  /* orthographic screen window: aspect * view height */
  m.projection = IMG_PROJ_ORTHO;
  m.fov = 12.0;
  T_EQ_INT(img_camera_matrices(&m, 37, 23, w2c, w2n, &sww, NULL), IMG_OK);
  T_CHECK(fabs(sww - 37.0 / 23.0 * 12.0) < 1e-5);
out:
  img_frame_free(f);
}

/* ---- 3. camera matrices against naive rays ------------------------------- */

static void vnorm(double v[3]) {
  double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  v[0] /= l, v[1] /= l, v[2] /= l;
}

/* p (row vector, w = 1) times the row-major 4x4 m. */
static void xform(const float m[16], const double p[3], double out[4]) {
  int j;
  for (j = 0; j < 4; j++)
    out[j] = p[0] * m[0 * 4 + j] + p[1] * m[1 * 4 + j] + p[2] * m[2 * 4 + j] + m[12 + j];
}

static void test_matrices(void) {
  int proj, trial;
  for (proj = 0; proj < 2; proj++) {
    for (trial = 0; trial < 20; trial++) {
      img_meta m;
      float w2c[16], w2n[16], sww;
      double fwd[3], right[3], up[3], q[4];
      uint32_t w = 1 + (uint32_t)t_randn(300), h = 1 + (uint32_t)t_randn(300);
      double a = (double)w / h, half_h;
      int k, s;
      img_meta_init(&m);
      for (k = 0; k < 3; k++) {
        m.eye[k] = (double)t_randn(2001) / 100.0 - 10.0;
        m.target[k] = (double)t_randn(2001) / 100.0 - 10.0;
        m.up[k] = (double)t_randn(2001) / 1000.0 - 1.0;
      }
      m.projection = proj;
      m.fov = proj == IMG_PROJ_PERSPECTIVE ? 10.0 + (double)t_randn(150) : 0.5 + (double)t_randn(40);
      if (img_meta_check(&m, NULL) != IMG_OK) continue;    /* degenerate draw */
      T_EQ_INT(img_camera_matrices(&m, w, h, w2c, w2n, &sww, NULL), IMG_OK);

      /* naive basis: forward, right = forward x up, up' = right x forward */
      for (k = 0; k < 3; k++) fwd[k] = m.target[k] - m.eye[k];
      vnorm(fwd);
      right[0] = fwd[1] * m.up[2] - fwd[2] * m.up[1];
      right[1] = fwd[2] * m.up[0] - fwd[0] * m.up[2];
      right[2] = fwd[0] * m.up[1] - fwd[1] * m.up[0];
      vnorm(right);
      up[0] = right[1] * fwd[2] - right[2] * fwd[1];
      up[1] = right[2] * fwd[0] - right[0] * fwd[2];
      up[2] = right[0] * fwd[1] - right[1] * fwd[0];
      half_h = proj == IMG_PROJ_PERSPECTIVE ? tan(m.fov * M_PI / 360.0) : m.fov / 2.0;

      /* the eye goes to the camera origin, the target onto +z */
      xform(w2c, m.eye, q);
      T_CHECK(fabs(q[0]) < 1e-4 && fabs(q[1]) < 1e-4 && fabs(q[2]) < 1e-4);
      xform(w2c, m.target, q);
      {
        double dist = 0;
        for (k = 0; k < 3; k++) dist += (m.target[k] - m.eye[k]) * (m.target[k] - m.eye[k]);
        T_CHECK(fabs(q[0]) < 1e-4 && fabs(q[1]) < 1e-4 && fabs(q[2] - sqrt(dist)) < 1e-4);
      }

      /* rays through random pixel centres land on those centres */
      for (s = 0; s < 10; s++) {
        double px = (double)t_randn(w) + 0.5, py = (double)t_randn(h) + 0.5;
        double sx = (2.0 * px / w - 1.0) * a * half_h;   /* screen offsets */
        double sy = (1.0 - 2.0 * py / h) * half_h;
        double dist = 0.5 + (double)t_randn(1000) / 50.0, pt[3], nx, ny;
        for (k = 0; k < 3; k++) {
          if (proj == IMG_PROJ_PERSPECTIVE)
            pt[k] = m.eye[k] + dist * (fwd[k] + sx * right[k] + sy * up[k]);
          else
            pt[k] = m.eye[k] + sx * right[k] + sy * up[k] + dist * fwd[k];
        }
        xform(w2n, pt, q);
        nx = q[0] / q[3] * w;
        ny = q[1] / q[3] * h;
        /* well under the half pixel that separates edge and centre conventions */
        if (!T_CHECK(fabs(nx - px) < 0.05 && fabs(ny - py) < 0.05))
          fprintf(stderr, "  proj %d pixel (%g, %g) -> (%g, %g)\n", proj, px, py, nx, ny);
      }
    }
  }
}

/* ---- 4. rejections ----------------------------------------------------- */

enum fault {
  F_NONE, F_DROP_CHANNEL, F_WRONG_TYPE, F_DROP_ATTR, F_ATTR_TYPE, F_VERSION,
  F_PROJECTION, F_DEPTH, F_PIXEL, F_UNIT, F_SCENE_LONG
};

/* Write a W x H EXR with the C API: all misses, reads = pixel index, unit
** 0, the octrace attributes of it_meta(), NONE compression, an extra
** channel "extra", and the fault; arg picks the channel or attribute. */
static int write_fake(const char *path, enum fault fault, int arg) {
  enum { W = 9, H = 5 };
  static const char *chan[6] = {"Z", "hit.x", "hit.y", "hit.z", "reads", "unit"};
  static const char *attr[12] = {"octrace.version", "octrace.eye", "octrace.target",
                                 "octrace.up", "octrace.fov", "octrace.projection",
                                 "octrace.scene", "octrace.depth", "octrace.tile",
                                 "octrace.units", "octrace.traversal", "octrace.precision"};
  uint32_t data[7][W * H];
  exr_context_initializer_t ini = EXR_DEFAULT_CONTEXT_INITIALIZER;
  exr_context_t c = NULL;
  exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
  exr_chunk_info_t ci;
  exr_attr_v3d_t v = {{{1.0, 2.0, 3.0}}};
  img_meta m;
  int part, k, i, y, ok = 1, lines;
  float inf = INFINITY;
  char longname[300];

  it_meta(&m);
  for (i = 0; i < W * H; i++) {
    memcpy(&data[0][i], &inf, 4);
    data[1][i] = data[2][i] = data[3][i] = 0xFFFFFFFFu;
    data[4][i] = (uint32_t)i;
    data[5][i] = 0;
    data[6][i] = 7;
  }
  if (fault == F_PIXEL) {                /* a finite Z with miss coordinates */
    float z = 2.5f;
    memcpy(&data[0][W + 3], &z, 4);
  }
  if (fault == F_UNIT) data[5][2 * W + 1] = (uint32_t)m.units;

  ini.error_handler_fn = quiet;
  ok &= exr_start_write(&c, path, EXR_WRITE_FILE_DIRECTLY, &ini) == EXR_ERR_SUCCESS;
  ok &= ok && exr_add_part(c, NULL, EXR_STORAGE_SCANLINE, &part) == EXR_ERR_SUCCESS;
  ok &= ok && exr_initialize_required_attr_simple(c, part, W, H, EXR_COMPRESSION_NONE) ==
                  EXR_ERR_SUCCESS;
  for (k = 0; ok && k < 7; k++) {
    exr_pixel_type_t t = k == 0 ? EXR_PIXEL_FLOAT : EXR_PIXEL_UINT;
    if (fault == F_DROP_CHANNEL && k == arg) continue;
    if (fault == F_WRONG_TYPE && k == arg) t = t == EXR_PIXEL_FLOAT ? EXR_PIXEL_UINT : EXR_PIXEL_FLOAT;
    ok &= exr_add_channel(c, part, k < 6 ? chan[k] : "extra", t, EXR_PERCEPTUALLY_LINEAR,
                          1, 1) == EXR_ERR_SUCCESS;
  }
  for (k = 0; ok && k < 12; k++) {
    const char *n = attr[k];
    exr_result_t rv = EXR_ERR_SUCCESS;
    if (fault == F_DROP_ATTR && k == arg) continue;
    if (fault == F_ATTR_TYPE && k == arg) {
      rv = k == 6 || k == 5 || k >= 10 ? exr_attr_set_int(c, part, n, 1)
                                       : exr_attr_set_string(c, part, n, "1");
    } else if (k == 0) {
      rv = exr_attr_set_int(c, part, n, fault == F_VERSION ? IMG_FORMAT_VERSION + 1 : IMG_FORMAT_VERSION);
    } else if (k <= 3) {
      if (k == 2) v.z = 4.0;             /* target != eye */
      if (k == 3) v.x = 0.0, v.y = 1.0, v.z = 0.0;
      rv = exr_attr_set_v3d(c, part, n, &v);
    } else if (k == 4) {
      rv = exr_attr_set_double(c, part, n, 50.0);
    } else if (k == 5) {
      rv = exr_attr_set_string(c, part, n, fault == F_PROJECTION ? "fisheye" : "ortho");
    } else if (k == 6) {
      memset(longname, 'L', sizeof longname - 1);
      longname[sizeof longname - 1] = 0;
      rv = exr_attr_set_string(c, part, n, fault == F_SCENE_LONG ? longname : "fake");
    } else if (k <= 9) {
      rv = exr_attr_set_int(c, part, n, k == 7 ? (fault == F_DEPTH ? 22 : 8) : k == 8 ? 4 : m.units);
    } else {
      rv = exr_attr_set_string(c, part, n, k == 10 ? "restart" : "exact");
    }
    ok &= rv == EXR_ERR_SUCCESS;
  }
  ok &= ok && exr_write_header(c) == EXR_ERR_SUCCESS;
  ok &= ok && exr_get_scanlines_per_chunk(c, part, &lines) == EXR_ERR_SUCCESS;
  for (y = 0; ok && y < H; y += lines) {
    ok &= exr_write_scanline_chunk_info(c, part, y, &ci) == EXR_ERR_SUCCESS;
    ok &= ok && (y == 0 ? exr_encoding_initialize(c, part, &ci, &enc)
                        : exr_encoding_update(c, part, &ci, &enc)) == EXR_ERR_SUCCESS;
    for (k = 0; ok && k < enc.channel_count; k++) {
      exr_coding_channel_info_t *ch = &enc.channels[k];
      int src = 6;
      for (i = 0; i < 6; i++) {
        if (strcmp(ch->channel_name, chan[i]) == 0) src = i;
      }
      ch->encode_from_ptr = (const uint8_t *)(data[src] + (size_t)ci.start_y * W);
      ch->user_pixel_stride = 4;
      ch->user_line_stride = 4 * W;
      ch->user_bytes_per_element = 4;
      ch->user_data_type = ch->data_type;
    }
    if (ok && y == 0) ok &= exr_encoding_choose_default_routines(c, part, &enc) == EXR_ERR_SUCCESS;
    ok &= ok && exr_encoding_run(c, part, &enc) == EXR_ERR_SUCCESS;
  }
  exr_encoding_destroy(c, &enc);
  if (c) ok &= exr_finish(&c) == EXR_ERR_SUCCESS;
  return ok;
}

/* Set the dataWindow of the EXR bytes b (n long) to (0, 0) - (x1, y1);
** 0 when the attribute is not found. */
static int patch_window(unsigned char *b, size_t n, int32_t x1, int32_t y1) {
  static const char key[] = "dataWindow\0box2i";  /* name, type, both NUL-ended */
  const size_t klen = sizeof key;                 /* with the type's NUL */
  size_t i;
  int k;
  for (i = 0; i + klen + 20 <= n; i++) {
    if (memcmp(b + i, key, klen) == 0) {
      const uint32_t v[4] = {0, 0, (uint32_t)x1, (uint32_t)y1};
      unsigned char *p = b + i + klen + 4;         /* past the int32 size */
      for (k = 0; k < 16; k++) p[k] = (unsigned char)(v[k / 4] >> (8 * (k % 4)));
      return 1;
    }
  }
  return 0;
}

static void expect_reject(const char *name, img_status want) {
  img_frame *f = (img_frame *)&f;        /* must be reset to NULL */
  img_error err;
  img_meta m;
  char line[256];
  img_status st = img_exr_read(it_path(name), &f, &m, &err);
  if (!T_EQ_INT(st, want))
    fprintf(stderr, "  %s: %s\n", name, img_error_format(&err, line, sizeof line));
  T_CHECK(f == NULL);
  if (st == IMG_OK) img_frame_free(f);
  T_EQ_INT(err.status, st);
  T_CHECK(st == IMG_OK || err.what[0] != 0);
}

static void test_rejections(void) {
  img_meta m;
  img_frame *f, *g = NULL;
  img_error err;
  unsigned char *bytes;
  size_t n, cut;
  int k;
  char name[64];

  /* missing file, non-EXR file */
  T_EQ_INT(img_exr_read(it_path("none.exr"), &g, NULL, &err), IMG_E_IO);
  T_EQ_INT(err.sys_errno, ENOENT);
  T_CHECK(g == NULL);
  T_CHECK(it_spit(it_path("text.exr"), "this is not an OpenEXR file\n", 28));
  expect_reject("text.exr", IMG_E_EXR);
  T_CHECK(it_spit(it_path("empty.exr"), "", 0));
  expect_reject("empty.exr", IMG_E_EXR);

  /* truncated and corrupted copies of a good file */
  it_meta(&m);
  f = it_frame(37, 23, &m);
  T_EQ_INT(img_exr_write(it_path("good.exr"), f, &m, NULL), IMG_OK);
  bytes = it_slurp(it_path("good.exr"), &n);
  if (T_CHECK(bytes && n > 1000)) {
    static const double frac[] = {0.0, 0.001, 0.01, 0.05, 0.1, 0.3, 0.5, 0.9, 0.99};
    for (k = 0; k < (int)(sizeof frac / sizeof frac[0]); k++) {
      cut = (size_t)(frac[k] * (double)n);
      snprintf(name, sizeof name, "cut%d.exr", k);
      T_CHECK(it_spit(it_path(name), bytes, cut));
      g = NULL;
      T_CHECK(img_exr_read(it_path(name), &g, NULL, &err) != IMG_OK);
      T_CHECK(g == NULL);
    }
    T_CHECK(it_spit(it_path("cut_last.exr"), bytes, n - 1));
    T_CHECK(img_exr_read(it_path("cut_last.exr"), &g, NULL, &err) != IMG_OK);
    for (cut = n - 200; cut < n - 100; cut++) bytes[cut] ^= 0x5A; /* last chunk's zlib data */
    T_CHECK(it_spit(it_path("corrupt.exr"), bytes, n));
    T_CHECK(img_exr_read(it_path("corrupt.exr"), &g, NULL, &err) != IMG_OK);
    T_CHECK(g == NULL);
  }
  free(bytes);
  img_frame_free(f);

  /* a header claiming more pixels than the file can hold is rejected before
  ** the frame is allocated (the fuzzer's first find: a 25 GiB frame from a
  ** 1 KB file).  A 4 x 3 file (one chunk of about 200 bytes) patched to
  ** 32768 x 32768, whose chunk table alone outgrows the file, and to
  ** 32768 x 3, whose one chunk would unpack beyond IMG_EXR_MAX_RATIO; the
  ** most compressible frame the writer makes, all misses and 32768 wide
  ** (about 950:1), still reads */
  f = it_frame(4, 3, &m);
  T_EQ_INT(img_exr_write(it_path("small.exr"), f, &m, NULL), IMG_OK);
  img_frame_free(f);
  bytes = it_slurp(it_path("small.exr"), &n);
  if (T_CHECK(bytes && patch_window(bytes, n, 32767, 32767))) {
    T_CHECK(it_spit(it_path("huge.exr"), bytes, n));
    expect_reject("huge.exr", IMG_E_EXR);
    T_CHECK(patch_window(bytes, n, 32767, 2));
    T_CHECK(it_spit(it_path("wide.exr"), bytes, n));
    expect_reject("wide.exr", IMG_E_FORMAT);
  }
  free(bytes);
  f = NULL;
  if (T_EQ_INT(img_frame_create(IMG_MAX_DIM, 16, &f), IMG_OK)) {
    T_EQ_INT(img_exr_write(it_path("misses.exr"), f, &m, NULL), IMG_OK);
    g = NULL;
    T_EQ_INT(img_exr_read(it_path("misses.exr"), &g, NULL, &err), IMG_OK);
    img_frame_free(g);
  }
  img_frame_free(f);

  /* the fake builder without a fault reads back (NONE compression, extra
  ** channel), with the values it wrote */
  if (T_CHECK(write_fake(it_path("fake_ok.exr"), F_NONE, 0))) {
    img_meta back;
    g = NULL;
    T_EQ_INT(img_exr_read(it_path("fake_ok.exr"), &g, &back, &err), IMG_OK);
    if (T_CHECK(g != NULL)) {
      T_EQ_U64(g->width, 9);
      T_EQ_U64(g->height, 5);
      T_EQ_U64(g->reads[44], 44);
      T_CHECK(isinf(g->z[17]) && g->hit_y[17] == IMG_MISS_COORD && g->face[17] == IMG_FACE_NONE);
      T_EQ_INT(back.projection, IMG_PROJ_ORTHO);
      T_EQ_INT(back.depth, 8);
      T_EQ_INT(back.tile, 4);
      T_CHECK(strcmp(back.scene, "fake") == 0 && strcmp(back.traversal, "restart") == 0);
      T_CHECK(back.target[2] == 4.0 && back.up[1] == 1.0 && back.fov == 50.0);
    }
    img_frame_free(g);
  }

  /* one fault each */
  for (k = 0; k < 6; k++) {
    snprintf(name, sizeof name, "drop_ch%d.exr", k);
    T_CHECK(write_fake(it_path(name), F_DROP_CHANNEL, k));
    expect_reject(name, IMG_E_FORMAT);
    snprintf(name, sizeof name, "type_ch%d.exr", k);
    T_CHECK(write_fake(it_path(name), F_WRONG_TYPE, k));
    expect_reject(name, IMG_E_FORMAT);
  }
  for (k = 0; k < 12; k++) {
    snprintf(name, sizeof name, "drop_attr%d.exr", k);
    T_CHECK(write_fake(it_path(name), F_DROP_ATTR, k));
    expect_reject(name, IMG_E_FORMAT);
    snprintf(name, sizeof name, "type_attr%d.exr", k);
    T_CHECK(write_fake(it_path(name), F_ATTR_TYPE, k));
    expect_reject(name, IMG_E_FORMAT);
  }
  T_CHECK(write_fake(it_path("version.exr"), F_VERSION, 0));
  expect_reject("version.exr", IMG_E_VERSION);
  T_CHECK(write_fake(it_path("proj.exr"), F_PROJECTION, 0));
  expect_reject("proj.exr", IMG_E_FORMAT);
  T_CHECK(write_fake(it_path("depth.exr"), F_DEPTH, 0));
  expect_reject("depth.exr", IMG_E_FORMAT);
  T_CHECK(write_fake(it_path("pixel.exr"), F_PIXEL, 0));
  expect_reject("pixel.exr", IMG_E_FORMAT);
  T_CHECK(write_fake(it_path("unit.exr"), F_UNIT, 0));
  expect_reject("unit.exr", IMG_E_FORMAT);
  T_CHECK(write_fake(it_path("scene.exr"), F_SCENE_LONG, 0));
  expect_reject("scene.exr", IMG_E_FORMAT);
}

int main(void) {
  it_setup("test_img_exr");
  test_round_trips();
  test_header();
  test_matrices();
  test_rejections();
  return it_done();
}
