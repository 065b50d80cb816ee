/*
** test_img_atomic.c: a failed image write leaves no file (img.h parts 4 and
** 5, the "nothing appears at path" promise) and never touches an existing
** destination.
**
**   1. A destination in a directory that does not exist: IMG_E_IO with
**      ENOENT from both writers; nothing is created.
**   2. Invalid arguments, each on its own: NULL pointers, every metadata
**      field out of range, every frame rule broken, unknown preview
**      options.  Each gives IMG_E_ARG (IMG_E_LIMIT for sizes), a phrase in
**      img_error, and leaves the directory as it was: an existing
**      destination keeps its bytes.
**   3. Writes cut short by the system: RLIMIT_FSIZE (with SIGXFSZ ignored)
**      makes every write past the limit fail with EFBIG, at limits from 0
**      bytes to one byte short of the file, so the failure hits OpenEXR's
**      header, chunk and offset-table writes, libpng's rows, and the final
**      flush.  Each must report IMG_E_IO with EFBIG, leave no file and no
**      temporary, and keep an existing destination intact.  With the
**      limit equal to the file's size the same write succeeds, so the
**      limit, not the test, causes the failures.  Everything runs on both
**      temporary-file paths of fmt_afile (O_TMPFILE and the mkstemp
**      fallback, through the formats module's test hook).
*/
#include "img_test.h"

#include "fmt_internal.h"

#include <signal.h>
#include <sys/resource.h>

static const unsigned char OLD[] = "old destination contents\n";

/* The directory holds exactly `name` with the OLD bytes, and nothing else. */
static int only_old(const char *name) {
  size_t n = 0;
  unsigned char *b = it_slurp(it_path(name), &n);
  int ok = b && n == sizeof OLD && memcmp(b, OLD, n) == 0 && it_entries(it_dir) == 1;
  free(b);
  return ok;
}

static void reset_dir(const char *keep) {
  /* remove everything but `keep`, then (re)write it with OLD */
  DIR *dp = opendir(it_dir);
  struct dirent *e;
  if (dp) {
    while ((e = readdir(dp)) != NULL) {
      if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) remove(it_path(e->d_name));
    }
    closedir(dp);
  }
  if (keep) it_spit(it_path(keep), OLD, sizeof OLD);
}

/* ---- 1. missing directory -------------------------------------------- */

static void test_missing_dir(void) {
  img_meta m;
  img_frame *f;
  img_error err;
  char p[4200];
  it_meta(&m);
  f = it_frame(37, 23, &m);
  reset_dir(NULL);
  snprintf(p, sizeof p, "%s/no/such/dir/out.exr", it_dir);
  T_EQ_INT(img_exr_write(p, f, &m, &err), IMG_E_IO);
  T_EQ_INT(err.status, IMG_E_IO);
  T_EQ_INT(err.sys_errno, ENOENT);
  T_CHECK(!it_exists(p));
  snprintf(p, sizeof p, "%s/no/such/dir/out.png", it_dir);
  T_EQ_INT(img_png_write(p, f, &m, NULL, &err), IMG_E_IO);
  T_EQ_INT(err.sys_errno, ENOENT);
  T_CHECK(!it_exists(p));
  T_EQ_INT(it_entries(it_dir), 0);
  img_frame_free(f);
}

/* ---- 2. invalid arguments -------------------------------------------- */

typedef void (*meta_fault)(img_meta *m);
static void mf_eye(img_meta *m) { m->eye[1] = NAN; }
static void mf_target(img_meta *m) { m->target[2] = INFINITY; }
static void mf_same(img_meta *m) { memcpy(m->target, m->eye, sizeof m->eye); }
static void mf_upzero(img_meta *m) { m->up[0] = m->up[1] = m->up[2] = 0; }
static void mf_upparallel(img_meta *m) {
  int k;
  for (k = 0; k < 3; k++) m->up[k] = 3.0 * (m->target[k] - m->eye[k]);
}
static void mf_fov0(img_meta *m) { m->fov = 0; }
static void mf_fov180(img_meta *m) { m->fov = 180; }
static void mf_fovnan(img_meta *m) { m->fov = NAN; }
static void mf_orthoneg(img_meta *m) { m->projection = IMG_PROJ_ORTHO, m->fov = -1; }
static void mf_proj(img_meta *m) { m->projection = 2; }
static void mf_depth0(img_meta *m) { m->depth = 0; }
static void mf_depth22(img_meta *m) { m->depth = 22; }
static void mf_tile(img_meta *m) { m->tile = 0; }
static void mf_units0(img_meta *m) { m->units = 0; }
static void mf_units(img_meta *m) { m->units = 65536; }
static void mf_scene(img_meta *m) { memset(m->scene, 'x', sizeof m->scene); }
static void mf_trav(img_meta *m) { memset(m->traversal, 'x', sizeof m->traversal); }

typedef void (*frame_fault)(img_frame *f, size_t i);
static void ff_miss_coord(img_frame *f, size_t i) { f->z[i] = INFINITY, f->face[i] = IMG_FACE_NONE, f->hit_y[i] = 3; }
static void ff_miss_face(img_frame *f, size_t i) {
  f->z[i] = INFINITY;
  f->hit_x[i] = f->hit_y[i] = f->hit_z[i] = IMG_MISS_COORD;
  f->face[i] = IMG_FACE_XMAX;
}
static void ff_hit_coord(img_frame *f, size_t i) { f->z[i] = 1, f->face[i] = 0, f->hit_x[i] = 1, f->hit_y[i] = 1, f->hit_z[i] = IMG_MISS_COORD; }
static void ff_hit_face(img_frame *f, size_t i) { f->z[i] = 1, f->hit_x[i] = f->hit_y[i] = f->hit_z[i] = 2, f->face[i] = 6; }
static void ff_nan(img_frame *f, size_t i) { f->z[i] = NAN; }
static void ff_neginf(img_frame *f, size_t i) { f->z[i] = -INFINITY; }
static void ff_negz(img_frame *f, size_t i) { f->z[i] = -0.5f, f->hit_x[i] = f->hit_y[i] = f->hit_z[i] = 2, f->face[i] = 0; }
static void ff_depth(img_frame *f, size_t i) { f->z[i] = 1, f->hit_x[i] = 1u << 10, f->hit_y[i] = f->hit_z[i] = 0, f->face[i] = 0; }
static void ff_unit(img_frame *f, size_t i) { f->unit[i] = 6; }

static void expect_arg(img_status want, img_status st, const img_error *err, const char *what) {
  if (!T_EQ_INT(st, want)) fprintf(stderr, "  case: %s\n", what);
  T_CHECK(err->status == st && err->what[0] != 0);
  if (!T_CHECK(only_old("dest"))) fprintf(stderr, "  case: %s touched the directory\n", what);
}

static void test_arguments(void) {
  static const struct { meta_fault fn; const char *name; } mf[] = {
    {mf_eye, "eye NaN"}, {mf_target, "target inf"}, {mf_same, "target = eye"},
    {mf_upzero, "up zero"}, {mf_upparallel, "up parallel"}, {mf_fov0, "fov 0"},
    {mf_fov180, "fov 180"}, {mf_fovnan, "fov NaN"}, {mf_orthoneg, "ortho fov < 0"},
    {mf_proj, "projection 2"}, {mf_depth0, "depth 0"}, {mf_depth22, "depth 22"},
    {mf_tile, "tile 0"}, {mf_units0, "units 0"}, {mf_units, "units 65536"},
    {mf_scene, "scene unterminated"}, {mf_trav, "traversal unterminated"},
  };
  static const struct { frame_fault fn; const char *name; } ff[] = {
    {ff_miss_coord, "miss with coordinates"}, {ff_miss_face, "miss with face"},
    {ff_hit_coord, "hit with miss coordinate"}, {ff_hit_face, "hit with face 6"},
    {ff_nan, "Z NaN"}, {ff_neginf, "Z -inf"}, {ff_negz, "Z < 0"},
    {ff_depth, "voxel beyond depth"}, {ff_unit, "unit >= units"},
  };
  img_meta m, good;
  img_frame *f, *g = NULL;
  img_error err;
  img_png_opts o;
  const char *dest = it_path("dest");
  size_t k, n;

  it_meta(&good);
  f = it_frame(37, 23, &good);
  n = (size_t)f->width * f->height;
  reset_dir("dest");

  T_EQ_INT(img_exr_write(NULL, f, &good, &err), IMG_E_ARG);
  T_EQ_INT(img_exr_write(dest, NULL, &good, &err), IMG_E_ARG);
  T_EQ_INT(img_exr_write(dest, f, NULL, &err), IMG_E_ARG);
  T_EQ_INT(img_png_write(NULL, f, &good, NULL, &err), IMG_E_ARG);
  T_EQ_INT(img_png_write(dest, NULL, &good, NULL, &err), IMG_E_ARG);
  T_EQ_INT(img_exr_read(dest, NULL, NULL, &err), IMG_E_ARG);
  T_EQ_INT(img_exr_read(NULL, &g, NULL, &err), IMG_E_ARG);
  T_CHECK(only_old("dest"));

  for (k = 0; k < sizeof mf / sizeof mf[0]; k++) {
    m = good;
    mf[k].fn(&m);
    T_EQ_INT(img_meta_check(&m, NULL), IMG_E_ARG);
    expect_arg(IMG_E_ARG, img_exr_write(dest, f, &m, &err), &err, mf[k].name);
    expect_arg(IMG_E_ARG, img_png_write(dest, f, &m, NULL, &err), &err, mf[k].name);
  }
  for (k = 0; k < sizeof ff / sizeof ff[0]; k++) {
    size_t at = (k * 131 + 17) % n;
    uint32_t x = (uint32_t)(at % f->width), y = (uint32_t)(at / f->width);
    char want[40];
    img_frame *h = it_frame(37, 23, &good);
    ff[k].fn(h, at);
    expect_arg(IMG_E_ARG, img_exr_write(dest, h, &good, &err), &err, ff[k].name);
    snprintf(want, sizeof want, "pixel (%u, %u)", x, y);
    T_CHECK(strstr(err.what, want) != NULL);
    if (ff[k].fn != ff_depth && ff[k].fn != ff_unit) { /* need metadata */
      expect_arg(IMG_E_ARG, img_png_write(dest, h, NULL, NULL, &err), &err, ff[k].name);
    } else {
      T_EQ_INT(img_frame_check(h, NULL, NULL), IMG_OK);
    }
    img_frame_free(h);
  }
  img_png_opts_default(&o);
  o.mode = 7;
  expect_arg(IMG_E_ARG, img_png_write(dest, f, &good, &o, &err), &err, "mode 7");
  img_png_opts_default(&o);
  o.heat_norm = 9;
  expect_arg(IMG_E_ARG, img_png_write(dest, f, &good, &o, &err), &err, "norm 9");

  T_EQ_INT(img_frame_create(0, 5, &g), IMG_E_ARG);
  T_CHECK(g == NULL);
  T_EQ_INT(img_frame_create(5, IMG_MAX_DIM + 1, &g), IMG_E_LIMIT);
  T_CHECK(g == NULL);
  T_EQ_INT(img_frame_create(5, 5, NULL), IMG_E_ARG);
  img_frame_free(NULL);                  /* accepted */
  img_frame_free(f);
}

/* ---- 3. writes cut short ------------------------------------------------ */

typedef img_status (*writer)(const char *path, const img_frame *f, const img_meta *m);
static img_status w_exr(const char *path, const img_frame *f, const img_meta *m) {
  return img_exr_write(path, f, m, NULL);
}
static img_status w_png(const char *path, const img_frame *f, const img_meta *m) {
  img_png_opts o;
  img_png_opts_default(&o);
  o.mode = IMG_PNG_HEAT;
  o.legend = 1;
  return img_png_write(path, f, m, &o, NULL);
}
static img_status w_png_shaded(const char *path, const img_frame *f, const img_meta *m) {
  return img_png_write(path, f, m, NULL, NULL);
}

static struct rlimit saved_limit;

static int set_fsize(rlim_t n) {
  struct rlimit r = saved_limit;
  r.rlim_cur = n;
  return setrlimit(RLIMIT_FSIZE, &r) == 0;
}
static void restore_fsize(void) { setrlimit(RLIMIT_FSIZE, &saved_limit); }

/* Write with the file size limited to `limit` bytes; returns the status
** and the errno of the failure (through img_error). */
static img_status limited(writer wr, const char *name, const img_frame *f,
                          const img_meta *m, rlim_t limit, int *sys_errno) {
  img_status st;
  img_error err;
  memset(&err, 0, sizeof err);
  if (!set_fsize(limit)) return (img_status)-1;
  if (wr == w_exr) {
    st = img_exr_write(it_path(name), f, m, &err);
  } else {
    img_png_opts o;
    img_png_opts_default(&o);
    if (wr == w_png) o.mode = IMG_PNG_HEAT, o.legend = 1;
    st = img_png_write(it_path(name), f, m, &o, &err);
  }
  restore_fsize();
  *sys_errno = err.sys_errno;
  return st;
}

static void test_cut_short(void) {
  static const struct { writer wr; const char *name; } ws[] = {
    {w_exr, "cut.exr"}, {w_png, "cut.png"}, {w_png_shaded, "cut_shaded.png"}};
  img_meta m;
  img_frame *f;
  int path, k, e;
  it_meta(&m);
  f = it_frame(300, 200, &m);            /* a file of tens of kilobytes */
  T_CHECK(getrlimit(RLIMIT_FSIZE, &saved_limit) == 0);
  signal(SIGXFSZ, SIG_IGN);
  for (path = 0; path < 2; path++) {
    fmt_afile_force_mkstemp = path;
    for (k = 0; k < 3; k++) {
      const char *name = ws[k].name;
      long full;
      unsigned char *want;
      size_t wn = 0, gn = 0;
      rlim_t limits[12];
      int nl = 0, i;

      /* the full file, for its size and bytes */
      reset_dir(NULL);
      if (!T_EQ_INT(ws[k].wr(it_path(name), f, &m), IMG_OK)) continue;
      full = it_size(it_path(name));
      want = it_slurp(it_path(name), &wn);
      T_CHECK(full > 20000);
      limits[nl++] = 0;
      limits[nl++] = 1;
      limits[nl++] = 7;
      limits[nl++] = 100;
      limits[nl++] = 1000;
      limits[nl++] = 4095;
      limits[nl++] = 4096;
      limits[nl++] = 4097;
      limits[nl++] = (rlim_t)full / 2;
      limits[nl++] = (rlim_t)full - 100;
      limits[nl++] = (rlim_t)full - 1;

      for (i = 0; i < nl; i++) {
        img_status st;
        reset_dir(name);                 /* an old destination exists */
        st = limited(ws[k].wr, name, f, &m, limits[i], &e);
        if (!T_EQ_INT(st, IMG_E_IO))
          fprintf(stderr, "  %s, limit %ld, path %d\n", name, (long)limits[i], path);
        T_EQ_INT(e, EFBIG);
        if (!T_CHECK(only_old(name)))
          fprintf(stderr, "  %s, limit %ld: directory has %d entries\n", name,
                  (long)limits[i], it_entries(it_dir));
        reset_dir(NULL);                 /* and with no destination at all */
        st = limited(ws[k].wr, name, f, &m, limits[i], &e);
        T_EQ_INT(st, IMG_E_IO);
        T_EQ_INT(it_entries(it_dir), 0);
      }

      /* the control: a limit of exactly the file's size is enough */
      reset_dir(name);
      T_EQ_INT(limited(ws[k].wr, name, f, &m, (rlim_t)full, &e), IMG_OK);
      {
        unsigned char *got = it_slurp(it_path(name), &gn);
        T_CHECK(got && want && gn == wn && memcmp(got, want, wn) == 0);
        free(got);
      }
      T_EQ_INT(it_entries(it_dir), 1);
      free(want);
    }
  }
  fmt_afile_force_mkstemp = 0;
  signal(SIGXFSZ, SIG_DFL);
  reset_dir(NULL);
  img_frame_free(f);
}

int main(void) {
  it_setup("test_img_atomic");
  test_missing_dir();
  test_arguments();
  test_cut_short();
  return it_done();
}
