/*
** img_test.h: helpers shared by the image module's tests (test_img_*.c).
**
**   1. Scratch directories: a fresh mkdtemp() directory under
**      OCTRACE_IMG_SCRATCH (a configured path in the build tree), the
**      count of its entries (to prove no temporary is left behind), and its
**      removal when every check passed.
**   2. Synthetic frames and metadata: a frame of any size whose pixels mix
**      misses and hits of every face, with reads spread over 0..2^32-1
**      and units in tile order, all drawn from t_rand64() (fixed seed).
**   3. Small file helpers.
*/
#ifndef OCTRACE_IMG_TEST_H
#define OCTRACE_IMG_TEST_H

#include "img.h"
#include "t.h"

#include <dirent.h>
#include <errno.h>
#include <ftw.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#ifndef OCTRACE_IMG_SCRATCH
#error "OCTRACE_IMG_SCRATCH must be defined by the build"
#endif

/* ---- 1. scratch directories ------------------------------------------ */

static char it_dir[4096];                /* this test's directory */

/* Create the test's directory "<scratch>/<name>.XXXXXX"; exits on failure
** (a test that cannot set up must not pass). */
static inline const char *it_setup(const char *name) {
  snprintf(it_dir, sizeof it_dir, "%s/%s.XXXXXX", OCTRACE_IMG_SCRATCH, name);
  if (!mkdtemp(it_dir)) {
    fprintf(stderr, "cannot create %s: %s\n", it_dir, strerror(errno));
    exit(2);
  }
  return it_dir;
}

/* "<dir>/<name>" in a static rotating buffer (4 live at once). */
static inline const char *it_path(const char *name) {
  static char buf[4][4096];
  static int k;
  k = (k + 1) & 3;
  if (snprintf(buf[k], sizeof buf[k], "%s/%s", it_dir, name) >= (int)sizeof buf[k]) {
    fprintf(stderr, "path too long: %s/%s\n", it_dir, name);
    exit(2);
  }
  return buf[k];
}

/* Entries of directory d other than . and ..; -1 if it cannot be read. */
static inline int it_entries(const char *d) {
  DIR *dp = opendir(d);
  struct dirent *e;
  int n = 0;
  if (!dp) return -1;
  while ((e = readdir(dp)) != NULL) {
    if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0) n++;
  }
  closedir(dp);
  return n;
}

static inline int it_rm_(const char *p, const struct stat *sb, int flag, struct FTW *ftw) {
  (void)sb;
  (void)flag;
  (void)ftw;
  return remove(p);
}

/* t_done(), removing the directory only when everything passed (so a
** failure leaves the files to look at). */
static inline int it_done(void) {
  if (t_fail_ == 0) nftw(it_dir, it_rm_, 16, FTW_DEPTH | FTW_PHYS);
  else fprintf(stderr, "test files kept in %s\n", it_dir);
  return t_done();
}

/* ---- 2. synthetic frames ---------------------------------------------- */

/* Metadata with every field away from its default. */
static inline void it_meta(img_meta *m) {
  img_meta_init(m);
  m->eye[0] = 1.25, m->eye[1] = -3.5, m->eye[2] = 7.0;
  m->target[0] = 0.5, m->target[1] = 0.25, m->target[2] = 0.125;
  m->up[0] = 0.1, m->up[1] = 1.0, m->up[2] = -0.2;
  m->fov = 47.5;
  m->projection = IMG_PROJ_PERSPECTIVE;
  snprintf(m->scene, sizeof m->scene, "bunny00 (CGAL) \xc3\xa9");
  m->depth = 10;
  m->tile = 10;
  m->units = 6;
  snprintf(m->traversal, sizeof m->traversal, "shortstack:4");
  snprintf(m->precision, sizeof m->precision, "fixed");
}

/* A frame of w x h pixels for metadata m: about a third misses; hits with
** random Z (some 0), coordinates below 2^depth, every face; reads from 0
** to 2^32-1 with many small values; unit = tile index mod units. */
static inline img_frame *it_frame(uint32_t w, uint32_t h, const img_meta *m) {
  img_frame *f = NULL;
  uint32_t x, y, lim = 1u << m->depth;
  if (img_frame_create(w, h, &f) != IMG_OK) {
    fprintf(stderr, "cannot create a %ux%u frame\n", w, h);
    exit(2);
  }
  for (y = 0; y < h; y++) {
    for (x = 0; x < w; x++) {
      size_t i = img_index(f, x, y);
      uint64_t r = t_rand64();
      uint32_t tiles_x = (w + (uint32_t)m->tile - 1) / (uint32_t)m->tile;
      uint32_t tile = (y / (uint32_t)m->tile) * tiles_x + x / (uint32_t)m->tile;
      if (r % 3 != 0) {
        f->z[i] = (r >> 8) % 17 == 0 ? 0.0f : (float)((double)(r >> 11) / 9007199254740992.0 * 100.0);
        f->hit_x[i] = (uint32_t)(t_rand64() % lim);
        f->hit_y[i] = (uint32_t)(t_rand64() % lim);
        f->hit_z[i] = (uint32_t)(t_rand64() % lim);
        f->face[i] = (uint8_t)(t_rand64() % 6);
      }
      switch (t_rand64() % 4) {
      case 0: f->reads[i] = 0; break;
      case 1: f->reads[i] = (uint32_t)t_rand64(); break;
      default: f->reads[i] = (uint32_t)(t_rand64() % 200); break;
      }
      f->unit[i] = tile % (uint32_t)m->units;
    }
  }
  return f;
}

/* ---- 3. files ------------------------------------------------------------ */

static inline int it_exists(const char *p) {
  struct stat sb;
  return lstat(p, &sb) == 0;
}

static inline long it_size(const char *p) {
  struct stat sb;
  return stat(p, &sb) == 0 ? (long)sb.st_size : -1;
}

/* The whole file in a malloc'ed buffer (*n bytes); NULL on failure. */
static inline unsigned char *it_slurp(const char *p, size_t *n) {
  FILE *fp = fopen(p, "rb");
  unsigned char *b = NULL;
  long sz;
  *n = 0;
  if (!fp) return NULL;
  if (fseek(fp, 0, SEEK_END) == 0 && (sz = ftell(fp)) >= 0 && fseek(fp, 0, SEEK_SET) == 0) {
    b = malloc((size_t)sz + 1);
    if (b && fread(b, 1, (size_t)sz, fp) != (size_t)sz) {
      free(b);
      b = NULL;
    }
    if (b) *n = (size_t)sz;
  }
  fclose(fp);
  return b;
}

static inline int it_spit(const char *p, const void *b, size_t n) {
  FILE *fp = fopen(p, "wb");
  int ok;
  if (!fp) return 0;
  ok = fwrite(b, 1, n, fp) == n;
  return fclose(fp) == 0 && ok;
}

#endif
