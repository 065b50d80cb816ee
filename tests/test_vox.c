/*
** test_vox.c: unit tests of the voxel scene module (formats/voxel/vox.h).
**
** The central checks compare the fast voxelizer against the naive
** reference of vox_ref.cpp (every voxel of a widened bbox, lazy-exact CGAL
** kernel, no pruning, one thread):
**   - the real bunny (catalogue) at depths 6 and 7, through the full world
**     path, with index coordinates recomputed here from the documented
**     placement formula;
**   - hand-made hard cases (tests/data/meshes/hard.off: triangles in voxel
**     faces, along edges, touching corners, degenerate) and thousands of
**     random triangles snapped to a quarter-voxel grid, as a whole and one
**     triangle at a time;
** and the solid fill against analytic counts (cube, cube with a cavity) and
** against CGAL's Side_of_triangle_mesh (octahedron, sphere, tilted cube,
** bunny).  Also: tables, hash definition, placement, thread independence,
** write/read round trip, byte-identical rewrites, every reader check,
** library error statuses, and the size estimate behind max_voxels (near the
** true counts of the bunny and the cube, surface and solid, and a scene
** above the limit refused with nothing made).
**
** Data comes from OCTRACE_TESTDATA; catalogue meshes are extracted into
** $OCTRACE_CACHE, which ctest points into the build tree.
*/
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <xxhash.h>

#include "fmt.h"
#include "sanitizer.h"
#include "t.h"
#include "vox.h"
#include "vox_badvdb.h"
#include "vox_vdb.h"
#include "vox_int.h"
#include "vox_ref.h"

#define MESHES OCTRACE_TESTDATA "/data/meshes/"

static char tmpdir[256];

static const char *tmp(const char *name) {
  static char buf[64][512];   /* a ring: paths stay valid for 64 calls */
  static int k;
  k = (k + 1) & 63;
  snprintf(buf[k], sizeof buf[k], "%s/%s", tmpdir, name);
  return buf[k];
}

/* ---- helpers ---- */

static uint64_t *scene_codes(const vox_scene *s, size_t *n) {
  uint64_t *c = NULL;
  if (vox_scene_codes(s, &c, n) != VOX_OK) {
    T_CHECK(!"vox_scene_codes failed");
    *n = 0;
  }
  return c;
}

/* vox_scene_parents against the voxels: the distinct codes >> 3 in
** order, each with the OR of its voxels' octant bits (a naive pass over
** vox_scene_codes). */
static void check_parents(const vox_scene *s, const char *what) {
  size_t n = 0, np = 0;
  uint64_t *c = scene_codes(s, &n), *pc = NULL;
  uint8_t *pm = NULL;
  if (!T_EQ_INT(vox_scene_parents(s, &pc, &pm, &np), VOX_OK)) {
    free(c);
    return;
  }
  size_t k = 0;
  int ok = 1;
  for (size_t i = 0; i < n && ok; k++) {
    uint64_t p = c[i] >> 3;
    unsigned m = 0;
    for (; i < n && c[i] >> 3 == p; i++) m |= 1u << (c[i] & 7);
    ok = k < np && pc[k] == p && pm[k] == m;
  }
  if (!T_CHECK(ok && k == np)) fprintf(stderr, "  %s: parents differ at %zu (%zu of them)\n", what, k, np);
  T_CHECK(np ? pc && pm : !pc && !pm);
  free(c);
  free(pc);
  free(pm);
}

/* 1 when both code arrays are equal; prints the first difference. */
static int same_codes(const uint64_t *a, size_t na, const uint64_t *b, size_t nb,
                      const char *what) {
  size_t i = 0;
  while (i < na && i < nb && a[i] == b[i]) i++;
  if (i == na && i == nb) return T_CHECK(1);
  uint32_t x, y, z;
  if (i < na && (i >= nb || a[i] < b[i])) {
    fmt_morton_decode(a[i], &x, &y, &z);
    fprintf(stderr, "%s: only in first: (%u, %u, %u) (sizes %zu, %zu)\n", what, x, y, z, na, nb);
  } else {
    fmt_morton_decode(b[i], &x, &y, &z);
    fprintf(stderr, "%s: only in second: (%u, %u, %u) (sizes %zu, %zu)\n", what, x, y, z, na, nb);
  }
  return T_CHECK(!"voxel sets differ");
}

static vox_scene *index_scene(const double *uvw, size_t nv, const uint32_t *tris, size_t nt,
                              unsigned depth, int solid, unsigned threads) {
  vox_opts o;
  vox_opts_default(&o);
  o.depth = depth;
  o.solid = solid;
  o.threads = threads;
  vox_scene *s = NULL;
  vox_error e;
  vox_status st = vox_voxelize_index(uvw, nv, tris, nt, &o, &s, &e);
  if (!T_EQ_INT(st, VOX_OK)) {
    char b[300];
    fprintf(stderr, "  %s\n", vox_error_format(&e, b, sizeof b));
  }
  return s;
}

/* Compare the fast path with the reference on index-space triangles. */
static void check_surface_index(const double *uvw, size_t nv, const uint32_t *tris,
                                size_t nt, unsigned depth, const char *what) {
  uint64_t *ref = NULL;
  size_t nref = 0;
  T_EQ_INT(vref_surface(uvw, nv, tris, nt, depth, &ref, &nref), 0);
  for (unsigned th = 1; th <= 2; th++) {
    vox_scene *s = index_scene(uvw, nv, tris, nt, depth, 0, th);
    if (!s) continue;
    size_t n;
    uint64_t *c = scene_codes(s, &n);
    same_codes(c, n, ref, nref, what);
    T_EQ_U64(vox_scene_hash(s), vox_hash_codes(ref, nref));
    free(c);
    vox_scene_free(s);
  }
  free(ref);
}

static vox_mesh *load(const char *path) {
  vox_mesh *m = NULL;
  vox_error e;
  vox_status st = vox_mesh_load(path, NULL, &m, &e);
  if (!T_EQ_INT(st, VOX_OK)) {
    char b[300];
    fprintf(stderr, "  %s: %s\n", path, vox_error_format(&e, b, sizeof b));
  }
  return m;
}

static vox_mesh *open_arg(const char *arg) {
  vox_mesh *m = NULL;
  vox_error e;
  vox_status st = vox_mesh_open(arg, &m, &e);
  if (!T_EQ_INT(st, VOX_OK)) {
    char b[300];
    fprintf(stderr, "  %s: %s\n", arg, vox_error_format(&e, b, sizeof b));
  }
  return m;
}

static vox_scene *world_scene(const vox_mesh *m, unsigned depth, int solid, unsigned threads) {
  vox_opts o;
  vox_opts_default(&o);
  o.depth = depth;
  o.solid = solid;
  o.threads = threads;
  vox_scene *s = NULL;
  vox_error e;
  vox_status st = vox_voxelize(m, &o, &s, &e);
  if (!T_EQ_INT(st, VOX_OK)) {
    char b[300];
    fprintf(stderr, "  %s\n", vox_error_format(&e, b, sizeof b));
  }
  return s;
}

/* Index coordinates of a mesh by the formula of scene_vdb.md section 3,
** written out here independently of vox_place_fit.  Also checks that the
** scene recorded the same placement, bit for bit. */
static double *index_coords(const vox_mesh *m, unsigned depth, const vox_scene *s) {
  size_t nv = vox_mesh_vertex_count(m), nt = vox_mesh_triangle_count(m);
  const double *p = vox_mesh_vertices(m);
  const uint32_t *t = vox_mesh_triangles(m);
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (size_t i = 0; i < 3 * nt; i++)
    for (int d = 0; d < 3; d++) {
      double c = p[3 * (size_t)t[i] + (size_t)d];
      lo[d] = c < lo[d] ? c : lo[d];
      hi[d] = c > hi[d] ? c : hi[d];
    }
  double N = (double)(1u << depth), S = depth >= 2 ? N - 3 : 1, L = 0;
  for (int d = 0; d < 3; d++) L = hi[d] - lo[d] > L ? hi[d] - lo[d] : L;
  double size = L * N / S, origin[3];
  for (int d = 0; d < 3; d++) origin[d] = (lo[d] + hi[d]) * 0.5 - size * 0.5;
  double scale = N / size;
  if (s) {
    double so[3], ss;
    vox_scene_root(s, so, &ss);
    T_CHECK(ss == size && so[0] == origin[0] && so[1] == origin[1] && so[2] == origin[2]);
  }
  double *u = malloc((nv ? nv : 1) * 3 * sizeof *u);
  for (size_t i = 0; i < nv; i++)
    for (int d = 0; d < 3; d++) u[3 * i + d] = (p[3 * i + d] - origin[d]) * scale;
  return u;
}

static void check_surface_world(const vox_mesh *m, unsigned depth, const char *what) {
  vox_scene *s = world_scene(m, depth, 0, 2);
  if (!s) return;
  double *u = index_coords(m, depth, s);
  uint64_t *ref = NULL;
  size_t nref = 0;
  T_EQ_INT(vref_surface(u, vox_mesh_vertex_count(m), vox_mesh_triangles(m),
                        vox_mesh_triangle_count(m), depth, &ref, &nref), 0);
  size_t n;
  uint64_t *c = scene_codes(s, &n);
  same_codes(c, n, ref, nref, what);
  T_CHECK(n > 0);
  T_EQ_U64(vox_scene_hash(s), vox_hash_codes(ref, nref));
  free(c);
  free(ref);
  free(u);
  vox_scene_free(s);
}

/* The solid of a closed mesh by the reference: surface voxels of
** vref_surface, plus every other voxel whose centre Side_of_triangle_mesh
** puts inside.  A centre on the boundary must be a surface voxel. */
static void check_solid_ref(const double *u, size_t nv, const uint32_t *tris, size_t nt,
                            unsigned depth, const vox_scene *s, const char *what) {
  uint64_t *ref = NULL;
  size_t nref = 0;
  T_EQ_INT(vref_surface(u, nv, tris, nt, depth, &ref, &nref), 0);
  vref_inside *in = vref_inside_create(u, nv, tris, nt);
  if (!T_CHECK(in != NULL)) {
    free(ref);
    return;
  }
  uint32_t N = 1u << depth;
  size_t cap = nref + 1024, n = nref;
  uint64_t *all = malloc(cap * sizeof *all);
  memcpy(all, ref, nref * sizeof *all);
  size_t ri = 0, bad_boundary = 0;
  /* Walk voxels in Morton order so the membership test in ref is a merge. */
  for (uint64_t code = (uint64_t)1 << 3 * depth; code < (uint64_t)2 << 3 * depth; code++) {
    while (ri < nref && ref[ri] < code) ri++;
    if (ri < nref && ref[ri] == code) continue;
    uint32_t x, y, z;
    fmt_morton_decode(code, &x, &y, &z);
    int r = vref_inside_test(in, x + 0.5, y + 0.5, z + 0.5);
    if (r < 0) bad_boundary++;
    if (r == 1) {
      if (n == cap) {
        uint64_t *grown = realloc(all, (cap *= 2) * sizeof *all);
        if (!T_CHECK(grown != NULL)) break;
        all = grown;
      }
      all[n++] = code;
    }
  }
  (void)N;
  T_EQ_U64(bad_boundary, 0);
  /* Sort (insertion of interior codes broke the order). */
  uint64_t *tmpa = malloc((n ? n : 1) * sizeof *tmpa);
  vox_radix_sort(all, NULL, n, 3 * depth + 1, tmpa, NULL);
  free(tmpa);
  size_t nc;
  uint64_t *c = scene_codes(s, &nc);
  same_codes(c, nc, all, n, what);
  free(c);
  free(all);
  free(ref);
  vref_inside_free(in);
}

/* ---- 1. tables and hash ---- */

static void test_tables(void) {
  vox_tables_init();
  for (uint32_t p = 0; p < 512; p++) {
    uint32_t x = p & 7, y = p >> 3 & 7, z = p >> 6;
    uint64_t code = fmt_morton_encode(x, y, z, 3);
    T_EQ_U64(vox_local[p], code & 511);
    T_EQ_U64(vox_unlocal[vox_local[p]], p);
  }
  /* vox_brick_or_xyz against setting each voxel of OpenVDB's leaf order
  ** (bit y << 3 | z of word x) through the Morton code: single voxels,
  ** random blocks of every density, a full block, and OR into bits set. */
  int bad = 0;
  for (int t = 0; t < 2000; t++) {
    uint64_t w[8], m[8], want[8];
    for (int k = 0; k < 8; k++) {
      unsigned dens = (unsigned)t % 7;
      w[k] = t < 512 ? (k == t >> 6 ? 1ull << (t & 63) : 0) : t_rand64();
      for (unsigned d = 0; d < dens && t >= 512; d++) w[k] &= t_rand64();
      if (t == 1999) w[k] = ~0ull;
      m[k] = want[k] = t & 1 ? t_rand64() & t_rand64() : 0;
    }
    for (uint32_t x = 0; x < 8; x++)
      for (uint32_t y = 0; y < 8; y++)
        for (uint32_t z = 0; z < 8; z++)
          if (w[x] >> (y << 3 | z) & 1) {
            uint64_t b = fmt_morton_encode(x, y, z, 3) & 511;
            want[b >> 6] |= 1ull << (b & 63);
          }
    vox_brick_or_xyz(m, w);
    bad += memcmp(m, want, sizeof m) != 0;
  }
  T_EQ_INT(bad, 0);
}

static void test_hash(void) {
  /* Independent serialization: bytes by hand, one-shot XXH64. */
  size_t n = 3000;
  uint64_t *c = malloc(n * sizeof *c);
  unsigned char *b = malloc(8 * n);
  uint64_t v = 1ull << 30;
  for (size_t i = 0; i < n; i++) {
    v += 1 + t_randn(1000);
    c[i] = v;
    for (int k = 0; k < 8; k++) b[8 * i + (size_t)k] = (unsigned char)(v >> (8 * k));
  }
  T_EQ_U64(vox_hash_codes(c, n), XXH64(b, 8 * n, 0));
  T_EQ_U64(vox_hash_codes(c, 1), XXH64(b, 8, 0));
  T_EQ_U64(vox_hash_codes(NULL, 0), XXH64("", 0, 0));
  free(c);
  free(b);
  /* The test vectors of scene_vdb.md section 5. */
  T_EQ_U64(vox_hash_codes(NULL, 0), 0xef46db3751d8e999ull);
  double pts[6] = {0.5, 0.5, 0.5, 1.5, 1.5, 1.5};
  uint32_t tri[6] = {0, 0, 0, 1, 1, 1};
  vox_scene *s = index_scene(pts, 2, tri, 2, 1, 0, 1);
  if (s) {
    T_EQ_U64(vox_scene_voxel_count(s), 2);
    T_EQ_U64(vox_scene_hash(s), 0x5c7571ea586d7957ull);
    vox_scene_free(s);
  }
}

/* ---- 2. placement ---- */

static void test_place(void) {
  for (int it = 0; it < 200; it++) {
    unsigned D = 1 + (unsigned)t_randn(21);
    double lo[3], hi[3];
    for (int d = 0; d < 3; d++) {
      lo[d] = (double)(int64_t)t_randn(2000000) / 1000.0 - 1000.0;
      hi[d] = lo[d] + (double)(1 + t_randn(100000)) / 100.0;
    }
    vox_place p;
    if (!T_EQ_INT(vox_place_fit(lo, hi, D, &p, NULL), VOX_OK)) continue;
    double N = ldexp(1, (int)D), S = D >= 2 ? N - 3 : 1, ul[3], uh[3];
    vox_place_to_index(&p, lo, ul);
    vox_place_to_index(&p, hi, uh);
    int longest = 0;
    for (int d = 1; d < 3; d++)
      if (hi[d] - lo[d] > hi[longest] - lo[longest]) longest = d;
    double tol = 1e-9 * N;
    T_CHECK(fabs(uh[longest] - ul[longest] - S) <= tol);
    for (int d = 0; d < 3; d++) {
      T_CHECK(fabs((ul[d] + uh[d]) / 2 - N / 2) <= tol);   /* centred */
      T_CHECK(ul[d] >= (D >= 2 ? 1.5 : 0.5) - tol);         /* margin */
      T_CHECK(uh[d] <= N - (D >= 2 ? 1.5 : 0.5) + tol);
    }
    T_CHECK(p.scale == N / p.size);
  }
  double z[3] = {1, 2, 3}, nan3[3] = {NAN, 0, 0}, hi[3] = {2, 3, 4};
  vox_place p;
  T_EQ_INT(vox_place_fit(z, z, 5, &p, NULL), VOX_E_DEGENERATE);
  T_EQ_INT(vox_place_fit(nan3, hi, 5, &p, NULL), VOX_E_DEGENERATE);
  T_EQ_INT(vox_place_fit(z, hi, 0, &p, NULL), VOX_E_ARG);
  T_EQ_INT(vox_place_fit(z, hi, 22, &p, NULL), VOX_E_ARG);
}

/* ---- 3. surface: hard cases, random, bunny ---- */

static void test_hard_cases(void) {
  vox_mesh *m = load(MESHES "hard.off");
  if (!m) return;
  const double *u = vox_mesh_vertices(m);
  const uint32_t *t = vox_mesh_triangles(m);
  size_t nv = vox_mesh_vertex_count(m), nt = vox_mesh_triangle_count(m);
  T_EQ_U64(nt, 13);
  check_surface_index(u, nv, t, nt, 3, "hard.off");
  for (size_t i = 0; i < nt; i++) {
    char what[64];
    snprintf(what, sizeof what, "hard.off triangle %zu", i);
    check_surface_index(u, nv, t + 3 * i, 1, 3, what);
  }
  /* The in-face triangle z = 2 sets voxels on both sides (k = 1 and 2). */
  vox_scene *s = index_scene(u, nv, t, 1, 3, 0, 1);
  if (s) {
    T_CHECK(vox_scene_contains(s, 1, 1, 1) && vox_scene_contains(s, 1, 1, 2));
    T_CHECK(!vox_scene_contains(s, 1, 1, 0) && !vox_scene_contains(s, 1, 1, 3));
    vox_scene_free(s);
  }
  /* The point at corner (5, 5, 5) sets exactly the 8 voxels around it. */
  s = index_scene(u, nv, t + 3 * 3, 1, 3, 0, 1);
  if (s) {
    T_EQ_U64(vox_scene_voxel_count(s), 8);
    T_CHECK(vox_scene_contains(s, 4, 4, 4) && vox_scene_contains(s, 5, 5, 5));
    vox_scene_free(s);
  }
  vox_mesh_free(m);
}

/* A random coordinate on the quarter grid of [0, n], often an integer. */
static double rq(unsigned n) {
  uint64_t r = t_randn(4);
  return r == 0 ? (double)t_randn(n + 1) : (double)t_randn(4 * n + 1) / 4.0;
}

static void test_random_triangles(void) {
  enum { NT = 4000 };
  const unsigned D = 4, N = 16;
  double *u = malloc(NT * 9 * sizeof *u);
  uint32_t *t = malloc(NT * 3 * sizeof *t);
  for (size_t i = 0; i < NT; i++) {
    double *v = u + 9 * i;
    unsigned kind = (unsigned)t_randn(10);
    for (int k = 0; k < 9; k++) v[k] = rq(N);
    switch (kind) {
    case 0: /* in an axis plane */
    case 1: {
      int ax = (int)t_randn(3);
      v[3 + ax] = v[6 + ax] = v[ax];
      break;
    }
    case 2: /* two coincident vertices (segment) */
      for (int k = 0; k < 3; k++) v[3 + k] = v[k];
      break;
    case 3: /* a point */
      for (int k = 0; k < 3; k++) v[3 + k] = v[6 + k] = v[k];
      break;
    case 4: /* collinear: midpoint */
      for (int k = 0; k < 3; k++) v[6 + k] = (v[k] + v[3 + k]) / 2;
      break;
    case 5: /* small, near a lattice point */
      for (int k = 3; k < 9; k++) v[k] = fmin(N, fmax(0, v[k % 3] + ((double)t_randn(9) - 4) / 8));
      break;
    case 6: /* in an axis plane, then nudged off the lattice by an ulp or
            ** a hair: near-touching, where only the exact test can tell */
    case 7: {
      if (kind == 6) {
        int ax = (int)t_randn(3);
        v[3 + ax] = v[6 + ax] = v[ax];
      }
      for (int k = 0; k < 9; k++) {
        unsigned h = (unsigned)t_randn(6);
        if (h == 0) v[k] = nextafter(v[k], INFINITY);
        else if (h == 1) v[k] = nextafter(v[k], -INFINITY);
        else if (h == 2) v[k] += 0x1p-42;
        else if (h == 3) v[k] -= 0x1p-42;
        v[k] = fmin(N, fmax(0, v[k]));
      }
      break;
    }
    default: /* general, unsnapped */
      for (int k = 0; k < 9; k++) v[k] = (double)t_rand64() / 18446744073709551616.0 * N;
      break;
    }
    for (int k = 0; k < 3; k++) t[3 * i + (size_t)k] = (uint32_t)(3 * i + (size_t)k);
  }
  check_surface_index(u, 3 * NT, t, NT, D, "random triangles");
  for (size_t i = 0; i < 600; i++) {
    char what[64];
    snprintf(what, sizeof what, "random triangle %zu", i);
    check_surface_index(u, 3 * NT, t + 3 * i, 1, D, what);
  }
  free(u);
  free(t);
}

static void test_bunny_surface(void) {
  vox_mesh *m = open_arg("bunny");
  if (!m) return;
  T_EQ_U64(vox_mesh_triangle_count(m), vox_catalog_find("bunny")->triangles);
  T_CHECK(strcmp(vox_mesh_source(m), "bunny") == 0);
  check_surface_world(m, 6, "bunny d6");
  check_surface_world(m, 7, "bunny d7");
  /* Thread independence. */
  vox_scene *a = world_scene(m, 8, 0, 1), *b = world_scene(m, 8, 0, 2),
            *c = world_scene(m, 8, 0, 3);
  if (a && b && c) {
    size_t na, nb, nc;
    uint64_t *ca = scene_codes(a, &na), *cb = scene_codes(b, &nb), *cc = scene_codes(c, &nc);
    same_codes(ca, na, cb, nb, "bunny d8 1 vs 2 threads");
    same_codes(ca, na, cc, nc, "bunny d8 1 vs 3 threads");
    T_EQ_U64(vox_scene_hash(a), vox_scene_hash(b));
    free(ca);
    free(cb);
    free(cc);
  }
  vox_scene_free(a);
  vox_scene_free(b);
  vox_scene_free(c);
  vox_mesh_free(m);
}

static void test_degenerate_world(void) {
  vox_mesh *m = load(MESHES "segment.off");
  if (!m) return;
  for (unsigned d = 1; d <= 5; d++) check_surface_world(m, d, "segment.off");
  vox_scene *s = world_scene(m, 4, 0, 1);
  if (s) {
    /* The diagonal from (1.5,1.5,1.5) to (14.5,...) crosses voxel corners
    ** (k, k, k), where it touches all 8 voxels around each. */
    T_CHECK(vox_scene_contains(s, 2, 1, 1) && vox_scene_contains(s, 1, 1, 1));
    T_CHECK(!vox_scene_contains(s, 0, 0, 0) && !vox_scene_contains(s, 3, 1, 1));
    vox_scene_free(s);
  }
  vox_mesh_free(m);
}

/* ---- 4. solid ---- */

static void test_solid_cube(void) {
  vox_mesh *m = load(MESHES "cube.off");
  if (!m) return;
  for (unsigned D = 2; D <= 7; D++) {
    uint64_t N = 1u << D;
    vox_scene *sf = world_scene(m, D, 0, 2), *so = world_scene(m, D, 1, 2);
    if (!sf || !so) continue;
    uint64_t outer = (N - 2) * (N - 2) * (N - 2), inner = N >= 4 ? (N - 4) * (N - 4) * (N - 4) : 0;
    T_EQ_U64(vox_scene_voxel_count(so), outer);
    T_EQ_U64(vox_scene_voxel_count(sf), outer - inner);
    vox_stats st;
    vox_scene_stats(so, &st);
    T_EQ_U64(st.open_scanlines, 0);
    /* The outer layer stays empty. */
    size_t n;
    uint64_t *c = scene_codes(so, &n);
    size_t outside = 0;
    for (size_t i = 0; i < n; i++) {
      uint32_t x, y, z;
      fmt_morton_decode(c[i], &x, &y, &z);
      if (x == 0 || y == 0 || z == 0 || x == N - 1 || y == N - 1 || z == N - 1) outside++;
    }
    T_EQ_U64(outside, 0);
    free(c);
    vox_scene_free(sf);
    vox_scene_free(so);
  }
  vox_mesh_free(m);
}

static void test_solid_cavity(void) {
  vox_mesh *m = load(MESHES "cavity.off");
  if (!m) return;
  const double *u = vox_mesh_vertices(m);
  const uint32_t *t = vox_mesh_triangles(m);
  size_t nv = vox_mesh_vertex_count(m), nt = vox_mesh_triangle_count(m);
  for (unsigned th = 1; th <= 2; th++) {
    vox_scene *so = index_scene(u, nv, t, nt, 4, 1, th), *sf = index_scene(u, nv, t, nt, 4, 0, th);
    if (!so || !sf) continue;
    /* Outer cube touches voxels 1..14 (14^3); the cavity's free voxels are
    ** 6..9 (4^3).  Surface: two shells, 14^3 - 12^3 and 6^3 - 4^3. */
    T_EQ_U64(vox_scene_voxel_count(so), 14 * 14 * 14 - 4 * 4 * 4);
    T_EQ_U64(vox_scene_voxel_count(sf), (14 * 14 * 14 - 12 * 12 * 12) + (6 * 6 * 6 - 4 * 4 * 4));
    T_CHECK(!vox_scene_contains(so, 7, 8, 8) && vox_scene_contains(so, 3, 8, 8));
    vox_scene_free(so);
    vox_scene_free(sf);
  }
  vox_mesh_free(m);
}

static void test_solid_octahedron(void) {
  vox_mesh *m = load(MESHES "octahedron.off");
  if (!m) return;
  const double *u = vox_mesh_vertices(m);
  const uint32_t *t = vox_mesh_triangles(m);
  size_t nv = vox_mesh_vertex_count(m), nt = vox_mesh_triangle_count(m);
  vox_scene *s = index_scene(u, nv, t, nt, 4, 1, 2);
  if (s) check_solid_ref(u, nv, t, nt, 4, s, "octahedron solid");
  vox_scene_free(s);
  vox_mesh_free(m);
}

/* An icosphere of radius 1 (subdivision level 2, 320 triangles), built
** here: vertices are pushed onto the sphere, so the polyhedron contains
** the ball of radius r_in (its smallest face distance) and lies inside the
** unit ball. */
static vox_mesh *icosphere(double *r_in) {
  double t = (1 + sqrt(5)) / 2;
  double v0[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                      {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  uint32_t f0[20][3] = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11},
                        {1, 5, 9}, {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                        {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8}, {3, 8, 9},
                        {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  size_t nv = 12, nt = 20, cap = 12 + 30 * 5;
  double *v = malloc(cap * 3 * sizeof *v);
  uint32_t *f = malloc(20 * 16 * 3 * sizeof *f);
  memcpy(v, v0, sizeof v0);
  memcpy(f, f0, sizeof f0);
  for (int level = 0; level < 2; level++) {
    uint32_t *g = malloc(nt * 4 * 3 * sizeof *g);
    size_t ng = 0;
    for (size_t i = 0; i < nt; i++) {
      uint32_t a = f[3 * i], b = f[3 * i + 1], c = f[3 * i + 2], m[3];
      uint32_t e[3][2] = {{a, b}, {b, c}, {c, a}};
      for (int k = 0; k < 3; k++) {
        /* Find or add the midpoint (linear search: tiny mesh). */
        double p[3];
        for (int d = 0; d < 3; d++) p[d] = (v[3 * e[k][0] + d] + v[3 * e[k][1] + d]) / 2;
        size_t j;
        for (j = 0; j < nv; j++)
          if (v[3 * j] == p[0] && v[3 * j + 1] == p[1] && v[3 * j + 2] == p[2]) break;
        if (j == nv) {
          memcpy(v + 3 * nv, p, sizeof p);
          nv++;
        }
        m[k] = (uint32_t)j;
      }
      uint32_t q[4][3] = {{a, m[0], m[2]}, {b, m[1], m[0]}, {c, m[2], m[1]}, {m[0], m[1], m[2]}};
      memcpy(g + 3 * ng, q, sizeof q);
      ng += 4;
    }
    free(f);
    f = g;
    nt = ng;
  }
  /* Push onto the unit sphere only after subdividing (midpoints must be
  ** found by exact equality above). */
  for (size_t i = 0; i < nv; i++) {
    double l = sqrt(v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2]);
    for (int d = 0; d < 3; d++) v[3 * i + d] /= l;
  }
  *r_in = 1;
  for (size_t i = 0; i < nt; i++) {
    const double *a = v + 3 * f[3 * i], *b = v + 3 * f[3 * i + 1], *c = v + 3 * f[3 * i + 2];
    double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    double ln = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    double dist = fabs(n[0] * a[0] + n[1] * a[1] + n[2] * a[2]) / ln;
    if (dist < *r_in) *r_in = dist;
  }
  vox_mesh *m = NULL;
  T_EQ_INT(vox_mesh_from_arrays(v, nv, f, nt, &m, NULL), VOX_OK);
  free(v);
  free(f);
  return m;
}

static void test_solid_sphere(void) {
  double r_in;
  vox_mesh *m = icosphere(&r_in);
  if (!m) return;
  T_EQ_U64(vox_mesh_triangle_count(m), 320);
  const unsigned D = 5;
  vox_scene *s = world_scene(m, D, 1, 2);
  if (s) {
    double *u = index_coords(m, D, s);
    check_solid_ref(u, vox_mesh_vertex_count(m), vox_mesh_triangles(m),
                    vox_mesh_triangle_count(m), D, s, "sphere solid");
    /* Analytic bounds in index units: centre N/2, radius R = S/2. */
    double N = 32, R = (N - 3) / 2, c = N / 2, rin = r_in * R;
    size_t holes = 0, strays = 0;
    for (uint32_t x = 0; x < N; x++)
      for (uint32_t y = 0; y < N; y++)
        for (uint32_t z = 0; z < N; z++) {
          /* Farthest and nearest points of the voxel box from the centre. */
          double far2 = 0, near2 = 0;
          double p[3] = {x, y, z};
          for (int d = 0; d < 3; d++) {
            double lo = p[d] - c, hi = p[d] + 1 - c;
            double f = fmax(fabs(lo), fabs(hi)), nn = lo > 0 ? lo : hi < 0 ? -hi : 0;
            far2 += f * f;
            near2 += nn * nn;
          }
          int in = vox_scene_contains(s, x, y, z);
          if (far2 < rin * rin && !in) holes++;
          if (near2 > R * R * (1 + 1e-9) && in) strays++;
        }
    T_EQ_U64(holes, 0);
    T_EQ_U64(strays, 0);
    free(u);
    vox_scene_free(s);
  }
  vox_mesh_free(m);
}

static void test_solid_tilted_cube(void) {
  vox_mesh *cube = load(MESHES "cube.off");
  if (!cube) return;
  /* Rotate the cube about a generic axis so that nothing is axis-aligned. */
  double ang = 0.7, ax[3] = {0.3, 0.5, 0.81};
  double l = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
  for (int d = 0; d < 3; d++) ax[d] /= l;
  double cs = cos(ang), sn = sin(ang), R[3][3];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) R[i][j] = (i == j ? cs : 0) + (1 - cs) * ax[i] * ax[j];
  R[0][1] -= sn * ax[2]; R[0][2] += sn * ax[1];
  R[1][0] += sn * ax[2]; R[1][2] -= sn * ax[0];
  R[2][0] -= sn * ax[1]; R[2][1] += sn * ax[0];
  size_t nv = vox_mesh_vertex_count(cube);
  const double *p = vox_mesh_vertices(cube);
  double *q = malloc(nv * 3 * sizeof *q);
  for (size_t i = 0; i < nv; i++)
    for (int r = 0; r < 3; r++)
      q[3 * i + r] = R[r][0] * p[3 * i] + R[r][1] * p[3 * i + 1] + R[r][2] * p[3 * i + 2];
  vox_mesh *m = NULL;
  T_EQ_INT(vox_mesh_from_arrays(q, nv, vox_mesh_triangles(cube), vox_mesh_triangle_count(cube), &m, NULL), VOX_OK);
  free(q);
  vox_mesh_free(cube);
  if (!m) return;
  vox_scene *s = world_scene(m, 5, 1, 2);
  if (s) {
    double *u = index_coords(m, 5, s);
    check_solid_ref(u, nv, vox_mesh_triangles(m), vox_mesh_triangle_count(m), 5, s, "tilted cube solid");
    free(u);
  }
  vox_scene_free(s);
  vox_mesh_free(m);
}

static void test_solid_bunny(void) {
  vox_mesh *m = open_arg("bunny");
  if (!m) return;
  vox_scene *s = world_scene(m, 5, 1, 2);
  if (s) {
    double *u = index_coords(m, 5, s);
    check_solid_ref(u, vox_mesh_vertex_count(m), vox_mesh_triangles(m),
                    vox_mesh_triangle_count(m), 5, s, "bunny d5 solid");
    free(u);
  }
  vox_scene_free(s);
  /* Thread independence of the fill. */
  vox_scene *a = world_scene(m, 8, 1, 1), *b = world_scene(m, 8, 1, 2);
  if (a && b) {
    T_EQ_U64(vox_scene_voxel_count(a), vox_scene_voxel_count(b));
    T_EQ_U64(vox_scene_hash(a), vox_scene_hash(b));
    vox_stats st;
    vox_scene_stats(a, &st);
    T_EQ_U64(st.open_scanlines, 0);   /* the bunny is closed */
    T_CHECK(vox_scene_voxel_count(a) > st.surface_voxels);
    check_parents(a, "bunny d8 solid");    /* full bricks inside */
  }
  vox_scene_free(a);
  vox_scene_free(b);
  vox_mesh_free(m);
}

/* ---- 5. files ---- */

static int files_equal(const char *a, const char *b) {
  FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
  int eq = fa && fb;
  while (eq) {
    int ca = getc(fa), cb = getc(fb);
    if (ca != cb) eq = 0;
    if (ca == EOF) break;
  }
  if (fa) fclose(fa);
  if (fb) fclose(fb);
  return eq;
}

static void test_roundtrip(void) {
  vox_mesh *m = open_arg("bunny");
  if (!m) return;
  for (int solid = 0; solid <= 1; solid++) {
    vox_scene *s = world_scene(m, 6, solid, 2);
    if (!s) continue;
    vox_error e;
    const char *p1 = tmp("rt1.vdb"), *p2 = tmp("rt2.vdb");
    T_EQ_INT(vox_scene_write(s, p1, &e), VOX_OK);
    T_EQ_INT(vox_scene_write(s, p2, &e), VOX_OK);
    T_CHECK(files_equal(p1, p2));   /* no random UUID, no time stamps */
    vox_scene *r = NULL;
    if (T_EQ_INT(vox_scene_open(p1, &r, &e), VOX_OK)) {
      size_t na, nb;
      uint64_t *ca = scene_codes(s, &na), *cb = scene_codes(r, &nb);
      same_codes(ca, na, cb, nb, "round trip");
      free(ca);
      free(cb);
      check_parents(s, "bunny d6, made");
      check_parents(r, "bunny d6, read");
      T_EQ_U64(vox_scene_depth(r), 6);
      T_EQ_U64(vox_scene_hash(r), vox_scene_hash(s));
      T_EQ_U64(vox_scene_voxel_count(r), vox_scene_voxel_count(s));
      T_EQ_INT(vox_scene_solid(r), solid);
      T_EQ_U64(vox_scene_triangle_count(r), vox_mesh_triangle_count(m));
      double o1[3], o2[3], s1, s2, l1[3], h1[3], l2[3], h2[3];
      vox_scene_root(s, o1, &s1);
      vox_scene_root(r, o2, &s2);
      T_CHECK(s1 == s2 && o1[0] == o2[0] && o1[1] == o2[1] && o1[2] == o2[2]);
      vox_scene_mesh_bbox(s, l1, h1);
      vox_scene_mesh_bbox(r, l2, h2);
      T_CHECK(memcmp(l1, l2, sizeof l1) == 0 && memcmp(h1, h2, sizeof h1) == 0);
      T_CHECK(strcmp(vox_scene_source(r), "bunny") == 0);
      T_CHECK(strstr(vox_scene_source_file(r), "data/meshes/bunny00.off") != NULL);
    }
    vox_scene_free(r);
    vox_scene_free(s);
  }
  vox_mesh_free(m);
  /* Small depths: bricks smaller than a leaf. */
  vox_mesh *seg = load(MESHES "segment.off");
  for (unsigned d = 1; seg && d <= 3; d++) {
    vox_scene *s = world_scene(seg, d, 0, 1), *r = NULL;
    if (!s) continue;
    T_EQ_INT(vox_scene_write(s, tmp("small.vdb"), NULL), VOX_OK);
    if (T_EQ_INT(vox_scene_open(tmp("small.vdb"), &r, NULL), VOX_OK)) {
      T_EQ_U64(vox_scene_hash(r), vox_scene_hash(s));
      T_EQ_U64(vox_scene_voxel_count(r), vox_scene_voxel_count(s));
      check_parents(r, "segment, small depth");
    }
    vox_scene_free(r);
    vox_scene_free(s);
  }
  vox_mesh_free(seg);
}

/* Open path expecting status want and, when msg is not NULL, an error
** message containing msg (the rule that fired). */
static void expect_open_msg(const char *path, vox_status want, const char *msg, const char *what) {
  vox_scene *r = NULL;
  vox_error e;
  memset(&e, 0, sizeof e);
  vox_status st = vox_scene_open(path, &r, &e);
  char b[600];
  if (!T_EQ_INT(st, want)) fprintf(stderr, "  %s: %s\n", what, vox_error_format(&e, b, sizeof b));
  if (msg && !T_CHECK(strstr(vox_error_format(&e, b, sizeof b), msg) != NULL))
    fprintf(stderr, "  %s: '%s' lacks '%s'\n", what, b, msg);
  T_CHECK(st == VOX_OK ? r != NULL : r == NULL);
  vox_scene_free(r);
}
static void expect_open(const char *path, vox_status want, const char *what) {
  expect_open_msg(path, want, NULL, what);
}

/* vox_scene_open(path) with the address space capped 2 GiB above its
** current size, so that a regressed allocation blow-up fails the check
** (VOX_E_NOMEM) instead of exhausting the machine.  Uncapped under
** AddressSanitizer or ThreadSanitizer (sanitizer.h), whose shadow memory
** needs terabytes of address space. */
static vox_status open_capped(const char *path, vox_error *e) {
  vox_scene *r = NULL;
#ifndef T_SHADOW_SANITIZER
  struct rlimit old, cap;
  unsigned long pages = 0;
  FILE *f = fopen("/proc/self/statm", "r");
  int capped = f && fscanf(f, "%lu", &pages) == 1 && getrlimit(RLIMIT_AS, &old) == 0;
  if (f) fclose(f);
  if (capped) {
    cap = old;
    cap.rlim_cur = (rlim_t)pages * (rlim_t)sysconf(_SC_PAGESIZE) + ((rlim_t)2 << 30);
    if (old.rlim_cur != RLIM_INFINITY && cap.rlim_cur > old.rlim_cur) cap.rlim_cur = old.rlim_cur;
    capped = setrlimit(RLIMIT_AS, &cap) == 0;
  }
#endif
  vox_status st = vox_scene_open(path, &r, e);
#ifndef T_SHADOW_SANITIZER
  if (capped) setrlimit(RLIMIT_AS, &old);
#endif
  vox_scene_free(r);
  return st;
}

static void test_reader_errors(void) {
  vox_mesh *m = load(MESHES "cube.off");
  if (!m) return;
  vox_scene *s = world_scene(m, 4, 0, 1);
  vox_mesh_free(m);
  if (!s) return;
  const char *good = tmp("good.vdb"), *bad = tmp("bad.vdb");
  T_EQ_INT(vox_scene_write(s, good, NULL), VOX_OK);
  expect_open(good, VOX_OK, "good");
  static const struct { int defect; vox_status want; const char *what; const char *msg; } cases[] = {
    {VBAD_RENAME_GRID, VOX_E_FORMAT, "no voxels grid", "no grid named 'voxels'"},
    /* OpenVDB's writer gives a FloatGrid a variable-length delayed-load
    ** record, which the metadata pre-check refuses before the type check. */
    {VBAD_FLOAT_GRID, VOX_E_FORMAT, "float grid", "__delayedload"},
    {VBAD_NO_DEPTH, VOX_E_FORMAT, "no depth", "'depth' missing"},
    {VBAD_DEPTH_STRING, VOX_E_FORMAT, "depth as string", "'depth' missing or not int32"},
    {VBAD_DEPTH_0, VOX_E_FORMAT, "depth 0", "depth 0 outside"},
    {VBAD_DEPTH_22, VOX_E_FORMAT, "depth 22", "depth 22 outside"},
    {VBAD_VERSION_1, VOX_E_FORMAT, "version 1", "scene version 1 (this build reads 2"},
    {VBAD_VERSION_3, VOX_E_FORMAT, "version 3", "scene version 3"},
    {VBAD_NO_GRID_HASH, VOX_E_FORMAT, "no grid hash", "'grid_hash' missing"},
    {VBAD_NO_HASH, VOX_E_FORMAT, "no hash", "'voxel_hash' missing"},
    {VBAD_HASH_FORMAT, VOX_E_FORMAT, "hash format", "'voxel_hash' missing or not 16"},
    {VBAD_HASH_VALUE, VOX_E_HASH, "hash value", "voxel hash mismatch"},
    {VBAD_EXTRA_VOXEL, VOX_E_FORMAT, "extra voxel, count unchanged", "voxel_count says"},
    {VBAD_EXTRA_COUNTED, VOX_E_HASH, "extra voxel, count updated", "voxel hash mismatch"},
    {VBAD_OUTSIDE_HIGH, VOX_E_FORMAT, "voxel at x = 2^D", "outside [0, "},
    {VBAD_OUTSIDE_NEG, VOX_E_FORMAT, "voxel at x = -1", "outside [0, "},
    {VBAD_XFORM, VOX_E_FORMAT, "transform", "transform disagrees"},
    {VBAD_NO_SIZE, VOX_E_FORMAT, "no root_size", "'root_size' missing"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    unlink(bad);
    if (!T_EQ_INT(vbad_rewrite(good, bad, cases[i].defect), 0)) continue;
    expect_open_msg(bad, cases[i].want, cases[i].msg, cases[i].what);
  }
  /* Not a VDB file, a truncated one, a missing one. */
  expect_open(MESHES "cube.off", VOX_E_VDB, "not a vdb");
  FILE *f = fopen(good, "rb");
  static unsigned char buf[1 << 16];
  size_t n = f ? fread(buf, 1, sizeof buf, f) : 0;
  if (f) fclose(f);
  T_CHECK(n > 0 && n < sizeof buf);
  /* OpenVDB file format versions before 224 are refused before OpenVDB
  ** reads them (it trusts their sizes too). */
  for (int k = 0; k < 2 && n >= 12; k++) {
    unsigned char save[4];
    memcpy(save, buf + 8, 4);
    memcpy(buf + 8, k ? "\0\0\0\0" : "\337\0\0\0", 4); /* 223, 0 */
    FILE *g = fopen(bad, "wb");
    if (g) fwrite(buf, 1, n, g), fclose(g);
    memcpy(buf + 8, save, 4);
    expect_open_msg(bad, VOX_E_FORMAT, k ? "format version 0 (" : "format version 223 (", "old file format");
  }
  /* A grid descriptor whose type name, or instance parent name, claims
  ** 1.9 GB: refused from its length by the pre-check (vox_scene.c), before
  ** OpenVDB sizes a string by it. */
  for (int k = 0; k < 2 && n > 0; k++) {
    static const char dkey[] = "\6\0\0\0voxels\17\0\0\0Tree_bool_5_4_3";
    unsigned char *at = memmem(buf, n, dkey, sizeof dkey - 1);
    if (!T_CHECK(at != NULL)) continue;
    at += k ? sizeof dkey - 1 : 10;               /* the length to damage */
    unsigned char save[4];
    memcpy(save, at, 4);
    memcpy(at, "\0\0\0\163", 4);                  /* 0x73000000 */
    FILE *g = fopen(bad, "wb");
    if (g) fwrite(buf, 1, n, g), fclose(g);
    memcpy(at, save, 4);
    expect_open_msg(bad, VOX_E_FORMAT, "truncated OpenVDB file (grid descriptor at byte",
                    k ? "instance parent name length" : "type name length");
  }
  /* A file whose header the pre-check and OpenVDB read one byte apart
  ** (the VDB fuzz target's find), so that only the adapter's own check of
  ** each descriptor, at OpenVDB's position, stops the 1.9 GB string. */
  expect_open_msg(OCTRACE_FUZZ_CORPUS "/vdb/oom-descriptor-length", VOX_E_FORMAT,
                  "grid descriptor: 1929379840 bytes at byte 99", "descriptor past the file");
  /* A damaged grid: one bit flipped in its topology (the first byte
  ** after the transform's 144 bytes), in its leaf buffers (the last byte
  ** of the file), or in the grid_hash digits, is caught by the grid hash
  ** before OpenVDB reads the grid. */
  for (int k = 0; k < 3 && n > 0; k++) {
    static const char hkey[] = "\11\0\0\0grid_hash\6\0\0\0string\20\0\0\0";
    static const char xkey[] = "\30\0\0\0UniformScaleTranslateMap";
    unsigned char *at = k == 0   ? memmem(buf, n, xkey, sizeof xkey - 1)
                        : k == 1 ? buf + n - 1
                                 : memmem(buf, n, hkey, sizeof hkey - 1);
    if (!T_CHECK(at != NULL)) continue;
    if (k == 0) at += sizeof xkey - 1 + 144;
    if (k == 2) at += sizeof hkey - 1;
    const unsigned char save = *at;
    *at = k == 2 ? (unsigned char)(*at == '0' ? '1' : '0') : (unsigned char)(*at ^ 1);
    FILE *g = fopen(bad, "wb");
    if (g) fwrite(buf, 1, n, g), fclose(g);
    *at = save;
    static const char *const what[] = {"topology bit flipped", "leaf byte flipped", "grid_hash changed"};
    expect_open_msg(bad, VOX_E_FORMAT, "the file is damaged", what[k]);
  }
  for (size_t cut = 0; cut < n; cut += n / 7 + 1) {
    FILE *g = fopen(bad, "wb");
    fwrite(buf, 1, cut, g);
    fclose(g);
    vox_scene *r = NULL;
    T_CHECK(vox_scene_open(bad, &r, NULL) != VOX_OK && r == NULL);
  }
  /* Corrupt lengths inside the grid, before its topology: the value of
  ** the grid metadata "source" and the transform's type name claim
  ** 1.75 GB.  The pre-check rejects both before OpenVDB would allocate
  ** (fuzz_vdb's first find: 5 GB and 25 s to reject a 10 KB file). */
  static const struct { const char *key; size_t klen; const char *what; } lens[] = {
    {"\6\0\0\0source\6\0\0\0string", 20, "grid metadata"},
    {"\30\0\0\0UniformScaleTranslateMap", 28, "grid transform"},
  };
  for (size_t i = 0; i < sizeof lens / sizeof lens[0]; i++) {
    unsigned char *at = memmem(buf, n, lens[i].key, lens[i].klen);
    if (!T_CHECK(at != NULL)) continue;
    size_t o = (size_t)(at - buf) + (i == 0 ? lens[i].klen : 0);  /* the length */
    unsigned char save[4];
    memcpy(save, buf + o, 4);
    memcpy(buf + o, "\0\0\0\x68", 4);
    FILE *g = fopen(bad, "wb");
    if (g) fwrite(buf, 1, n, g), fclose(g);
    memcpy(buf + o, save, 4);
    vox_scene *r = NULL;
    vox_error e;
    memset(&e, 0, sizeof e);
    T_EQ_INT(vox_scene_open(bad, &r, &e), VOX_E_FORMAT);
    T_CHECK(r == NULL && strstr(e.what, lens[i].what) != NULL);
  }
  /* The root's child count, 13 bytes into the topology (after the 144
  ** bytes of the map: buffer count, background, tile count), claims 620
  ** million children, and the file is sealed again (a crafted file: its
  ** grid_hash matches).  OpenVDB reads on past the end of the file without
  ** noticing; the reader's stream throws at the first such read (fuzz_vdb:
  ** 24 GB and the OOM killer for a 12 KB file). */
  {
    static unsigned char cb[sizeof buf];
    memcpy(cb, buf, n);
    unsigned char *at = memmem(cb, n, "\30\0\0\0UniformScaleTranslateMap", 28);
    size_t o = at ? (size_t)(at - cb) + 28 + 144 + 9 : 0;
    if (T_CHECK(at != NULL && o + 4 <= n && cb[o] == 1 && cb[o + 1] == 0)) {
      memcpy(cb + o, "\1\0\0\x25", 4);
      T_EQ_INT(vox_vdb_seal(cb, n, NULL), VOX_OK);
      FILE *g = fopen(bad, "wb");
      if (g) fwrite(cb, 1, n, g), fclose(g);
      vox_error e;
      memset(&e, 0, sizeof e);
      T_EQ_INT(open_capped(bad, &e), VOX_E_FORMAT);
      T_CHECK(strstr(e.what, "past the end") != NULL);
    }
  }
  vox_scene *r = NULL;
  vox_error e;
  T_EQ_INT(vox_scene_open(tmp("missing.vdb"), &r, &e), VOX_E_IO);
  T_EQ_INT(e.sys_errno, ENOENT);
  vox_scene_free(s);

  /* An active tile (as a pruned grid would hold) is read as its voxels. */
  const unsigned D = 8;
  size_t nt = 128 * 128 * 128, k = 0;
  uint64_t *codes = malloc(nt * sizeof *codes), *tmpa = malloc(nt * sizeof *tmpa);
  for (uint32_t x = 0; x < 128; x++)
    for (uint32_t y = 0; y < 128; y++)
      for (uint32_t z = 0; z < 128; z++) codes[k++] = fmt_morton_encode(x, y, z, D);
  vox_radix_sort(codes, NULL, nt, 3 * D + 1, tmpa, NULL);
  if (T_EQ_INT(vbad_write_tile(bad, D, nt, vox_hash_codes(codes, nt)), 0)) {
    if (T_EQ_INT(vox_scene_open(bad, &r, NULL), VOX_OK)) {
      size_t nr;
      uint64_t *cr = scene_codes(r, &nr);
      same_codes(cr, nr, codes, nt, "tile");
      free(cr);
    }
    vox_scene_free(r);
  }
  free(codes);
  free(tmpa);
}

/* ---- 6. meshes, catalogue, errors ---- */

/* vox_estimate against true counts, and max_voxels.  The bounds are loose
** on purpose: the estimate only has to tell a scene that fits in memory
** from one that cannot, and the header of VOX_DEFAULT_MAX_VOXELS quotes
** 1.1-1.6 at depth 10 on the catalogue. */
static void test_estimate(void) {
  struct { const char *mesh; unsigned depth; int solid; double lo, hi; } cases[] = {
      {"bunny", 9, 0, 1.0, 2.5},  {"bunny", 10, 0, 1.0, 2.0},
      {"bunny", 8, 1, 1.0, 1.5},  {MESHES "cube.off", 6, 0, 0.9, 2.0},
      {MESHES "cube.off", 7, 1, 1.0, 1.3},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    vox_mesh *m = cases[i].mesh[0] == '/' ? load(cases[i].mesh) : open_arg(cases[i].mesh);
    if (!m) continue;
    double *uvw = index_coords(m, cases[i].depth, NULL);
    const double est =
        vox_estimate(uvw, vox_mesh_triangles(m), vox_mesh_triangle_count(m), cases[i].solid);
    vox_scene *s = world_scene(m, cases[i].depth, cases[i].solid, 0);
    if (s) {
      const double r = est / (double)vox_scene_voxel_count(s);
      if (!T_CHECK(r >= cases[i].lo && r <= cases[i].hi))
        fprintf(stderr, "  %s depth %u solid %d: estimate %.0f, %llu voxels\n", cases[i].mesh,
                cases[i].depth, cases[i].solid, est, (unsigned long long)vox_scene_voxel_count(s));
      /* Just below the estimate: refused before any work, nothing made. */
      vox_scene_free(s);
      s = NULL;
      vox_opts o;
      vox_opts_default(&o);
      o.depth = cases[i].depth;
      o.solid = cases[i].solid;
      o.max_voxels = (uint64_t)est - 1;
      vox_error e;
      T_EQ_INT(vox_voxelize(m, &o, &s, &e), VOX_E_LIMIT);
      T_CHECK(s == NULL && strstr(e.what, "above max_voxels") != NULL);
      o.max_voxels = 0; /* no limit */
      if (T_EQ_INT(vox_voxelize(m, &o, &s, &e), VOX_OK)) T_CHECK(vox_scene_voxel_count(s) > 0);
    }
    vox_scene_free(s);
    free(uvw);
    vox_mesh_free(m);
  }
  /* The default limit, checked on the estimate alone (a broken check
  ** would make voxelizing these run out of memory): the cube's surface at
  ** depth 21 is far above it, at depth 10 well below. */
  vox_opts d;
  vox_opts_default(&d);
  T_EQ_U64(d.max_voxels, VOX_DEFAULT_MAX_VOXELS);
  vox_mesh *cube = load(MESHES "cube.off");
  if (cube) {
    for (unsigned depth = 10; depth <= 21; depth += 11) {
      double *uvw = index_coords(cube, depth, NULL);
      const double est =
          vox_estimate(uvw, vox_mesh_triangles(cube), vox_mesh_triangle_count(cube), 0);
      T_CHECK(depth == 21 ? est > 1e12 : est < (double)VOX_DEFAULT_MAX_VOXELS / 10);
      free(uvw);
    }
    vox_mesh_free(cube);
  }
  T_CHECK(strcmp(vox_strerror(VOX_E_LIMIT), "scene too large") == 0);
}

static void test_meshes_and_errors(void) {
  vox_mesh *m = NULL;
  vox_error e;
  T_EQ_INT(vox_mesh_load(MESHES "no-such-file.off", NULL, &m, &e), VOX_E_IO);
  T_EQ_INT(e.sys_errno, ENOENT);
  T_CHECK(m == NULL);
  vox_status st = vox_mesh_load(MESHES "empty.off", NULL, &m, &e);
  T_CHECK(st == VOX_E_MESH || st == VOX_E_EMPTY);
  const char *zero = tmp("zero.off");
  FILE *f = fopen(zero, "w");
  if (f) fclose(f);
  T_EQ_INT(vox_mesh_load(zero, NULL, &m, &e), VOX_E_EMPTY);
  T_EQ_INT(vox_mesh_open("nosuchscene", &m, &e), VOX_E_NAME);
  vox_mesh_free(NULL);
  vox_scene_free(NULL);

  m = load(MESHES "flat.off");
  if (m) {
    vox_opts o;
    vox_opts_default(&o);
    vox_scene *s = NULL;
    T_EQ_INT(vox_voxelize(m, &o, &s, &e), VOX_E_DEGENERATE);
    T_CHECK(s == NULL);
    vox_mesh_free(m);
  }
  m = load(MESHES "cube.off");
  if (m) {
    vox_opts o;
    vox_opts_default(&o);
    vox_scene *s = NULL;
    o.depth = 0;
    T_EQ_INT(vox_voxelize(m, &o, &s, &e), VOX_E_ARG);
    o.depth = 22;
    T_EQ_INT(vox_voxelize(m, &o, &s, &e), VOX_E_ARG);
    vox_mesh_free(m);
  }
  double bad[9] = {0, 0, 0, 17, 0, 0, 0, 1, 0};
  uint32_t tri[3] = {0, 1, 2};
  vox_opts o;
  vox_opts_default(&o);
  o.depth = 4;
  vox_scene *s = NULL;
  T_EQ_INT(vox_voxelize_index(bad, 3, tri, 1, &o, &s, &e), VOX_E_ARG);
  /* max_voxels holds for index-space scenes too (test_estimate). */
  double big[9] = {0, 0, 0, 16, 0, 0, 0, 16, 16};
  o.max_voxels = 100;
  T_EQ_INT(vox_voxelize_index(big, 3, tri, 1, &o, &s, &e), VOX_E_LIMIT);
  T_CHECK(s == NULL);
  o.max_voxels = VOX_DEFAULT_MAX_VOXELS;
  uint32_t badtri[3] = {0, 1, 3};
  T_EQ_INT(vox_mesh_from_arrays(bad, 3, badtri, 1, &m, &e), VOX_E_ARG);

  /* Catalogue: every entry resolvable here has its expected count; the
  ** teapot is one of three 992-triangle teapots of its file. */
  for (size_t i = 0; i < vox_catalog_count(); i++) {
    const vox_catalog_entry *c = vox_catalog_get(i);
    T_CHECK(vox_catalog_find(c->name) == c);
    m = open_arg(c->name);
    if (m) T_EQ_U64(vox_mesh_triangle_count(m), c->triangles);
    vox_mesh_free(m);
  }
  T_CHECK(vox_catalog_get(vox_catalog_count()) == NULL);
  const vox_catalog_entry *tp = vox_catalog_find("teapot");
  if (T_CHECK(tp && tp->node)) {
    vox_mesh *all = load(tp->file);
    if (all) T_EQ_U64(vox_mesh_triangle_count(all), 3 * tp->triangles);
    vox_mesh_free(all);
    m = open_arg("teapot");
    if (m) T_CHECK(strstr(vox_mesh_source_file(m), "#Teapot01") != NULL);
    vox_mesh_free(m);
  }
}

int main(void) {
  snprintf(tmpdir, sizeof tmpdir, "/tmp/test_vox.XXXXXX");
  if (!mkdtemp(tmpdir)) {
    perror("mkdtemp");
    return 1;
  }
  test_tables();
  test_hash();
  test_place();
  test_hard_cases();
  test_random_triangles();
  test_degenerate_world();
  test_bunny_surface();
  test_solid_cube();
  test_solid_cavity();
  test_solid_octahedron();
  test_solid_sphere();
  test_solid_tilted_cube();
  test_solid_bunny();
  test_roundtrip();
  test_reader_errors();
  test_meshes_and_errors();
  test_estimate();
  const char *names[] = {"rt1.vdb", "rt2.vdb", "small.vdb", "good.vdb", "bad.vdb", "zero.off"};
  for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) unlink(tmp(names[i]));
  rmdir(tmpdir);
  return t_done();
}
