/*
** test_tg.c: the SVO and the ordered traversal against naive references.
**
**   1. SVO: every node's descriptor (tg_svo_descriptor, from the fast
**      layout) equals the one recomputed from the voxel list by brute force
**      (for each possible child, is any voxel below it?).
**   2. Hits: for random rays and camera rays, on random and sphere-shell
**      scenes, tg_trace_ray's hit equals a brute-force scan of every voxel
**      (closed boxes, entry = max(0, per-axis entries), least entry, then
**      least code), including +0/-0 components and rays that start inside.
**   3. Reads: equal those of a naive recursive reference that walks the
**      model through tg_svo_descriptor, with boxes recomputed from the
**      Morton code at every node, children ordered by (entry, octant).
**   4. Tiles and units: every pixel is traced by exactly one unit (block,
**      interleave), each unit's pixels follow its tiles in order.
*/
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmt.h"
#include "t.h"
#include "tg.h"
#include "tg_check.h"
#include "tg_internal.h"

static int cmp_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return x < y ? -1 : x > y;
}

/* Entry of the closed box [lo, lo + size]^3 for ray r (t >= 0), or -1. */
static double box_entry(const tg_ray *r, const double lo[3], double size) {
  double en = 0, ex = INFINITY;
  for (int a = 0; a < 3; a++) {
    double p0 = lo[a], p1 = lo[a] + size;
    if (r->d[a] == 0) {
      if (!(p0 <= r->o[a] && r->o[a] <= p1)) return -1;
      continue;
    }
    double t0 = (p0 - r->o[a]) / r->d[a], t1 = (p1 - r->o[a]) / r->d[a];
    if (t0 > t1) { double t = t0; t0 = t1; t1 = t; }
    if (t0 > en) en = t0;
    if (t1 < ex) ex = t1;
  }
  return en <= ex ? en : -1;
}

static void box_of(uint64_t code, unsigned D, double lo[3], double *size) {
  uint32_t x, y, z;
  unsigned d = fmt_morton_decode(code, &x, &y, &z);
  *size = (double)(1ull << (D - d));
  lo[0] = x * *size;
  lo[1] = y * *size;
  lo[2] = z * *size;
}

/* Naive reference traversal over the model. */
typedef struct ref {
  const tg_svo *s;
  unsigned D;
  const tg_ray *r;
  uint64_t reads[100000];
  size_t n;
  double best_t;
  uint64_t best;
} ref;

static void ref_visit(ref *R, uint64_t code) {
  R->reads[R->n++] = code;
  int desc = tg_svo_descriptor(R->s, code);
  unsigned d = fmt_morton_depth(code);
  struct { double e; unsigned o; } k[8];
  int n = 0;
  for (unsigned o = 0; o < 8; o++) {
    if (!((desc >> (2 * o)) & 3)) continue;
    double lo[3], size;
    box_of(code << 3 | o, R->D, lo, &size);
    double e = box_entry(R->r, lo, size);
    if (e < 0) continue;
    int j = n++;
    while (j > 0 && k[j - 1].e > e) { k[j] = k[j - 1]; j--; }
    k[j].e = e;
    k[j].o = o;
  }
  for (int i = 0; i < n; i++) {
    uint64_t c = code << 3 | k[i].o;
    if (k[i].e > R->best_t) break;
    if (k[i].e == R->best_t && (R->best >> (3 * (R->D - d - 1))) <= c) break;
    if (((desc >> (2 * k[i].o)) & 3) == 2) {
      R->best_t = k[i].e;
      R->best = c;
    } else {
      ref_visit(R, c);
    }
  }
}

static void check_ray(const tg_svo *s, const uint64_t *vox, size_t nv, const tg_ray *r, int *bad) {
  unsigned D = tg_svo_depth(s);
  static uint64_t reads[100000];
  size_t n;
  tg_hit h;
  tg_method m = {FMT_TRAV_ORDERED, FMT_PREC_DOUBLE, 0};
  if (!T_EQ_INT(tg_trace_ray(s, &m, r, reads, 100000, &n, &h), TG_OK)) return;
  /* Brute-force hit. */
  double bt = INFINITY;
  uint64_t bc = 0;
  for (size_t i = 0; i < nv; i++) {
    double lo[3], size;
    box_of(vox[i], D, lo, &size);
    double e = box_entry(r, lo, size);
    if (e >= 0 && (e < bt || (e == bt && vox[i] < bc))) { bt = e; bc = vox[i]; }
  }
  int ok = (bc == 0) ? !h.hit : (h.hit && h.voxel == bc && h.t == bt);
  /* Reference reads. */
  static ref R;
  R.s = s;
  R.D = D;
  R.r = r;
  R.n = 0;
  R.best_t = INFINITY;
  R.best = UINT64_MAX;
  double root[3] = {0, 0, 0};
  if (nv && box_entry(r, root, (double)(1ull << D)) >= 0) ref_visit(&R, 1);
  ok = ok && R.n == n && !memcmp(R.reads, reads, n * sizeof *reads);
  if (!ok && (*bad)++ < 5)
    fprintf(stderr, "ray o=(%.17g,%.17g,%.17g) d=(%.17g,%.17g,%.17g): hit %d %llx t=%.17g, brute %llx t=%.17g, reads %zu ref %zu\n",
            r->o[0], r->o[1], r->o[2], r->d[0], r->d[1], r->d[2], h.hit, (unsigned long long)h.voxel, h.t,
            (unsigned long long)bc, bt, n, R.n);
}

static double frand(void) { return (double)(t_rand64() >> 11) / 9007199254740992.0; }

static void test_scene(unsigned D, uint64_t *vox, size_t nv, int rays) {
  qsort(vox, nv, sizeof *vox, cmp_u64);
  size_t k = 0;
  for (size_t i = 0; i < nv; i++) if (!k || vox[i] != vox[k - 1]) vox[k++] = vox[i];
  nv = k;
  tg_svo *s;
  if (!T_EQ_INT(tg_svo_build(vox, nv, D, &s), TG_OK)) return;
  T_EQ_U64(tg_svo_voxels(s), nv);
  /* 1. Descriptors by brute force for every node of every level. */
  int dbad = 0;
  for (unsigned d = 0; d < D; d++) {
    size_t shift = 3 * (D - d);
    for (size_t i = 0; i < nv; i++) {
      uint64_t node = vox[i] >> shift;
      if (i && (vox[i - 1] >> shift) == node) continue;
      unsigned want = 0;
      for (size_t j = i; j < nv && (vox[j] >> shift) == node; j++)
        want |= (d + 1 == D ? 2u : 1u) << (2 * ((vox[j] >> (shift - 3)) & 7));
      if (tg_svo_descriptor(s, node) != (int)want) dbad++;
    }
  }
  T_EQ_INT(dbad, 0);
  T_EQ_INT(tg_svo_descriptor(s, 2), -1);
  /* 1b. The same octree from the voxels' parents (tg_svo_build_parents):
  ** the same nodes per level and the same descriptor for every node. */
  uint64_t *par = malloc((nv ? nv : 1) * sizeof *par);
  uint8_t *pm = malloc(nv ? nv : 1);
  size_t np = 0;
  for (size_t i = 0; i < nv; i++) {
    if (!np || par[np - 1] != vox[i] >> 3) { par[np] = vox[i] >> 3; pm[np++] = 0; }
    pm[np - 1] |= (uint8_t)(1u << (vox[i] & 7));
  }
  tg_svo *sp = NULL;
  if (T_EQ_INT(tg_svo_build_parents(par, pm, np, D, &sp), TG_OK)) {
    T_EQ_U64(tg_svo_voxels(sp), nv);
    T_EQ_U64(tg_svo_bytes(sp), tg_svo_bytes(s));
    int pbad = 0;
    for (unsigned d = 0; d < D; d++) {
      pbad += tg_svo_level_nodes(sp, d) != tg_svo_level_nodes(s, d);
      for (size_t i = 0; i < nv; i++) {
        uint64_t node = vox[i] >> 3 * (D - d);
        if (tg_svo_descriptor(sp, node) != tg_svo_descriptor(s, node)) pbad++;
      }
    }
    T_EQ_INT(pbad, 0);
  }
  tg_svo_free(sp);
  tg_svo_free(NULL);                       /* accepted */
  free(par);
  free(pm);
  /* 2, 3. Rays. */
  double N = (double)(1ull << D);
  int bad = 0;
  for (int i = 0; i < rays; i++) {
    tg_ray r;
    int kind = i % 4;
    for (int a = 0; a < 3; a++) {
      r.o[a] = kind == 3 ? frand() * N : -0.5 * N + 2 * N * frand();
      r.d[a] = 2 * frand() - 1;
    }
    if (kind == 1) { r.d[i % 3] = (i & 8) ? -0.0 : 0.0; r.o[i % 3] = floor(r.o[i % 3]); } /* on a plane, parallel */
    if (kind == 2) for (int a = 0; a < 3; a++) { r.o[a] = floor(r.o[a]); r.d[a] = (double)((int)(t_randn(5)) - 2); } /* lattice */
    if (r.d[0] == 0 && r.d[1] == 0 && r.d[2] == 0) r.d[0] = 1;
    check_ray(s, vox, nv, &r, &bad);
  }
  T_EQ_INT(bad, 0);
  tg_svo_free(s);
}

static void test_traversal(void) {
  /* Random voxels at small depths. */
  for (unsigned D = 1; D <= 6; D++) {
    size_t nv = 1 + t_randn(D < 4 ? 8u << D : 300);
    uint64_t *v = malloc(nv * sizeof *v);
    for (size_t i = 0; i < nv; i++) {
      uint32_t m = (1u << D) - 1;
      v[i] = fmt_morton_encode((uint32_t)t_rand64() & m, (uint32_t)t_rand64() & m, (uint32_t)t_rand64() & m, D);
    }
    test_scene(D, v, nv, 3000);
    free(v);
  }
  /* A sphere shell at depth 6: every voxel whose box meets the sphere. */
  unsigned D = 6;
  double N = 64, c = 32, R = 20;
  uint64_t *v = malloc(64 * 64 * 64 * sizeof *v);
  size_t nv = 0;
  for (uint32_t x = 0; x < N; x++)
    for (uint32_t y = 0; y < N; y++)
      for (uint32_t z = 0; z < N; z++) {
        double lo2 = 0, hi2 = 0, p[3] = {x, y, z};
        for (int a = 0; a < 3; a++) {
          double a0 = p[a] - c, a1 = p[a] + 1 - c;
          double near = a0 > 0 ? a0 : (a1 < 0 ? a1 : 0), far = fabs(a0) > fabs(a1) ? a0 : a1;
          lo2 += near * near;
          hi2 += far * far;
        }
        if (lo2 <= R * R && R * R <= hi2) v[nv++] = fmt_morton_encode(x, y, z, D);
      }
  test_scene(D, v, nv, 4000);
  free(v);
  /* The empty scene: no reads, no hit. */
  tg_svo *s;
  T_EQ_INT(tg_svo_build(NULL, 0, 5, &s), TG_OK);
  tg_ray r = {{-1, 3, 3}, {1, 0, 0}};
  uint64_t reads[8];
  size_t n = 99;
  tg_hit h;
  tg_method m = {FMT_TRAV_ORDERED, FMT_PREC_DOUBLE, 0};
  T_EQ_INT(tg_trace_ray(s, &m, &r, reads, 8, &n, &h), TG_OK);
  T_EQ_U64(n, 0);
  T_EQ_INT(h.hit, 0);
  tg_svo_free(s);
  /* Unsorted input is refused. */
  uint64_t two[2] = {fmt_morton_encode(1, 0, 0, 3), fmt_morton_encode(0, 0, 0, 3)};
  T_EQ_INT(tg_svo_build(two, 2, 3, &s), TG_E_ARG);
  /* So are parents out of order, repeated, of the wrong depth, with an
  ** empty mask or missing arrays, and depths outside 1..21; none, and the
  ** root alone at depth 1, are fine. */
  uint64_t pa[2] = {fmt_morton_encode(1, 0, 0, 2), fmt_morton_encode(0, 0, 1, 2)};
  uint64_t pdup[2] = {pa[0], pa[0]}, pdeep[2] = {pa[0] << 3, pa[1] << 3};
  uint8_t ma[2] = {0x81, 0x10}, mz[2] = {0x81, 0};
  if (T_EQ_INT(tg_svo_build_parents(pa, ma, 2, 3, &s), TG_OK)) {
    T_EQ_U64(tg_svo_voxels(s), 3);
    T_EQ_INT(tg_svo_descriptor(s, pa[1]), 2 << 8);
    T_EQ_INT(tg_svo_descriptor(s, pa[0] >> 3), 1 << 2 | 1 << 8);
    tg_svo_free(s);
  }
  uint64_t rev[2] = {pa[1], pa[0]};
  T_EQ_INT(tg_svo_build_parents(rev, ma, 2, 3, &s), TG_E_ARG);
  T_CHECK(s == NULL);
  T_EQ_INT(tg_svo_build_parents(pdup, ma, 2, 3, &s), TG_E_ARG);
  T_EQ_INT(tg_svo_build_parents(pdeep, ma, 2, 3, &s), TG_E_ARG);
  T_EQ_INT(tg_svo_build_parents(pa, mz, 2, 3, &s), TG_E_ARG);
  T_EQ_INT(tg_svo_build_parents(NULL, ma, 2, 3, &s), TG_E_ARG);
  T_EQ_INT(tg_svo_build_parents(pa, NULL, 2, 3, &s), TG_E_ARG);
  T_EQ_INT(tg_svo_build_parents(pa, ma, 2, 0, &s), TG_E_ARG);
  T_EQ_INT(tg_svo_build_parents(pa, ma, 2, 22, &s), TG_E_ARG);
  if (T_EQ_INT(tg_svo_build_parents(NULL, NULL, 0, 4, &s), TG_OK)) {
    T_EQ_U64(tg_svo_nodes(s), 0);
    tg_svo_free(s);
  }
  uint64_t root = 1;
  uint8_t all = 0xFF;
  if (T_EQ_INT(tg_svo_build_parents(&root, &all, 1, 1, &s), TG_OK)) {
    T_EQ_U64(tg_svo_voxels(s), 8);
    T_EQ_INT(tg_svo_descriptor(s, 1), 0xAAAA);
    tg_svo_free(s);
  }
}

static void test_tiles(void) {
  const int assigns[] = {FMT_ASSIGN_BLOCK, FMT_ASSIGN_INTERLEAVE};
  for (int ai = 0; ai < 2; ai++)
    for (unsigned K = 1; K <= 7; K += 3) {
      tg_config cfg;
      memset(&cfg, 0, sizeof cfg);
      cfg.width = 37;
      cfg.height = 23;
      cfg.tile = 4;
      cfg.units = K;
      cfg.assign = assigns[ai];
      unsigned char *seen = calloc(37 * 23, 1);
      uint64_t total = 0;
      int order_ok = 1;
      for (unsigned u = 0; u < K; u++) {
        uint64_t n = tg_unit_rays(&cfg, u);
        total += n;
        long last_tile = -1;
        for (uint64_t i = 0; i < n; i++) {
          unsigned px, py;
          tg_unit_pixel(&cfg, u, i, &px, &py);
          if (px >= 37 || py >= 23) { order_ok = 0; continue; }
          seen[py * 37 + px]++;
          long tile = (long)(py / 4) * 10 + px / 4;
          if (cfg.assign == FMT_ASSIGN_INTERLEAVE && tile % (long)K != (long)u) order_ok = 0;
          if (tile != last_tile && cfg.assign == FMT_ASSIGN_INTERLEAVE && tile < last_tile) order_ok = 0;
          last_tile = tile;
        }
      }
      T_EQ_U64(total, 37 * 23);
      int once = 1;
      for (int i = 0; i < 37 * 23; i++) once &= seen[i] == 1;
      T_CHECK(once);
      T_CHECK(order_ok);
      free(seen);
    }
}

/* 5. The renderer: for each assignment and unit count, the trace written
** with 1 and with 2 threads (and small jobs, so they interleave; and a
** tiny tg_direct_room, so that rays overflow the job buffer's free room
** and are cast again) is the same file, and every ray in it equals
** tg_trace_ray of the pixel that tg_unit_pixel names (octant: that ray's
** reads of the unit). */
static void test_render(void) {
  unsigned D = 6;
  uint64_t v[400];
  size_t nv = 0;
  for (uint32_t x = 8; x < 56; x += 3)
    for (uint32_t y = 8; y < 56; y += 5) v[nv++] = fmt_morton_encode(x, y, 20 + (x * y) % 17, D);
  qsort(v, nv, sizeof *v, cmp_u64);
  tg_svo *s;
  if (!T_EQ_INT(tg_svo_build(v, nv, D, &s), TG_OK)) return;
  char dir[] = "/tmp/test_tg.XXXXXX";
  if (!mkdtemp(dir)) return;
  const int assigns[] = {FMT_ASSIGN_BLOCK, FMT_ASSIGN_INTERLEAVE, FMT_ASSIGN_OCTANT};
  const unsigned Ks[] = {1, 4, 11}; /* 11: octant's units 8 and up get no reads */
  for (int ai = 0; ai < 3; ai++)
    for (unsigned ki = 0; ki < 3; ki++) {
      const unsigned K = Ks[ki];
      tg_config cfg;
      memset(&cfg, 0, sizeof cfg);
      cfg.width = 45;
      cfg.height = 31;
      cfg.tile = 4;
      cfg.units = K;
      cfg.assign = assigns[ai];
      cfg.method.traversal = FMT_TRAV_ORDERED;
      cfg.method.precision = FMT_PREC_DOUBLE;
      cfg.place.size = 1.0;
      double lo[3] = {0.1, 0.1, 0.1}, hi[3] = {0.9, 0.9, 0.9};
      tg_camera_default(lo, hi, cfg.width, cfg.height, &cfg.camera);
      cfg.batch = 37;
      char path[2][300];
      for (int t = 0; t < 2; t++) {
        snprintf(path[t], sizeof path[t], "%s/r%d.trace", dir, t);
        fmt_trace_header h;
        fmt_trace_header_init(&h);
        h.depth = D;
        h.units = K;
        fmt_trace_writer *w;
        fmt_error e;
        T_EQ_INT(fmt_tw_create(path[t], &h, NULL, &w, &e), FMT_OK);
        cfg.threads = 1 + (unsigned)t;
        tg_stats st;
        fmt_status wst;
        const size_t keep_room = tg_direct_room;
        if (t == 1) tg_direct_room = 3;
        T_EQ_INT(tg_render(s, &cfg, w, NULL, NULL, NULL, &st, &wst), TG_OK);
        tg_direct_room = keep_room;
        T_EQ_U64(st.rays, 45 * 31);
        T_EQ_INT(fmt_tw_close(w, &e), FMT_OK);
        fmt_tw_free(w);
      }
      size_t n0, n1;
      char *b0 = t_slurp(path[0], &n0), *b1 = t_slurp(path[1], &n1);
      T_CHECK(b0 && b1 && n0 == n1 && !memcmp(b0, b1, n0));
      free(b0);
      free(b1);
      /* Every ray of every unit against a direct cast. */
      fmt_trace_reader *r;
      fmt_error e;
      if (!T_EQ_INT(fmt_tr_open(path[1], &r, &e), FMT_OK)) continue;
      uint64_t total = 0;
      T_EQ_U64(tgc_check_trace(s, &cfg, r, &total), 0);
      fmt_tr_free(r);
      unlink(path[0]);
      unlink(path[1]);
    }
  rmdir(dir);
  tg_svo_free(s);
}

int main(void) {
  test_traversal();
  test_tiles();
  test_render();
  return t_done();
}
