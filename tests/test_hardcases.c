/*
** test_hardcases.c: numerical stability of the traversals (issue 3, part 3).
**
** The hard-case suite runs every precision against `exact` on rays built to
** hit the degenerate spots of a voxel grid:
**   1. direction components +0 and -0 (axis-parallel rays, on and off
**      planes);
**   2. origins exactly on slab planes;
**   3. rays through shared voxel edges and corners (built exactly: origin =
**      lattice point - k * small integer direction);
**   4. rays grazing along faces (zero component, origin on a face plane);
**   5. rays starting on the root boundary, inside the scene, inside a voxel;
**   6. depth 21 with a small object;
**   7. camera rays at world scales 1e-6 and 1e6 (the world-to-index
**      rounding makes the ray "almost" hit corners).
** Every ray is cast with every traversal (ordered, thesis, restart,
** shortstack:2, shortstack:8).  Asserted for every ray, traversal and
** precision: no NaN anywhere in the output, a bounded number of steps and
** reads (tg_max_reads), the same result when cast twice; and double's hit
** and reads equal exact's in the same traversal on 100% of the suite.  float's and fixed's
** disagreements are counted and printed, not asserted.
**
** The watertight test: a closed mesh (an icosphere) voxelized as a surface;
** random rays from outside towards interior points must hit before they
** reach the point.  Asserted with 0 leaks for double; the leak counts for
** float and fixed are printed.
*/
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "t.h"
#include "tg.h"
#include "vox.h"

static const char *const PREC[] = {"float", "double", "fixed", "exact"};

static int cmp_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return x < y ? -1 : x > y;
}

static tg_svo *build(uint64_t *v, size_t n, unsigned D) {
  qsort(v, n, sizeof *v, cmp_u64);
  size_t k = 0;
  for (size_t i = 0; i < n; i++)
    if (!k || v[i] != v[k - 1]) v[k++] = v[i];
  tg_svo *s = NULL;
  T_EQ_INT(tg_svo_build(v, k, D, &s), TG_OK);
  return s;
}

typedef struct tally {
  unsigned long rays, mismatch[4];  /* per precision: hit or reads differ from exact */
  unsigned long hitdiff[4];         /* per precision: hit voxel differs */
  unsigned long bad;                /* NaN, unbounded, nondeterministic */
} tally;

static uint64_t ra[4][4096], rb[4096];

/* Cast r with every traversal in every precision, check, and compare each
** precision with exact in the same traversal.  The tally counts (ray,
** traversal) casts. */
static void cast_all(const tg_svo *s, const tg_ray *r, tally *ty, const char *what) {
  static const tg_method TRAVS[] = {{FMT_TRAV_ORDERED, 0, 0}, {FMT_TRAV_THESIS, 0, 0}, {FMT_TRAV_RESTART, 0, 0},
                                    {FMT_TRAV_SHORTSTACK, 0, 2}, {FMT_TRAV_SHORTSTACK, 0, 8}};
  static const char *const TNAME[] = {"ordered", "thesis", "restart", "shortstack:2", "shortstack:8"};
  for (size_t ti = 0; ti < sizeof TRAVS / sizeof *TRAVS; ti++) {
    size_t n[4], nb;
    tg_hit h[4], hb;
    size_t bound = tg_max_reads(s, &TRAVS[ti]);
    ty->rays++;
    for (int p = 0; p < 4; p++) {
      tg_method m = TRAVS[ti];
      m.precision = p;
      tg_status st = tg_trace_ray(s, &m, r, ra[p], 4096, &n[p], &h[p]);
      if (st == TG_E_ARG && p == FMT_PREC_FIXED) { n[p] = (size_t)-1; continue; } /* out of range */
      int ok = st == TG_OK && !isnan(h[p].t) && (h[p].hit ? h[p].t >= 0 && isfinite(h[p].t) : isinf(h[p].t)) &&
               h[p].steps <= bound && n[p] <= bound;
      /* Deterministic: the same again. */
      tg_status st2 = tg_trace_ray(s, &m, r, rb, 4096, &nb, &hb);
      ok = ok && st2 == st && nb == n[p] && !memcmp(rb, ra[p], nb * sizeof *rb) && hb.voxel == h[p].voxel &&
           hb.hit == h[p].hit;
      if (!ok) {
        ty->bad++;
        fprintf(stderr, "%s: %s %s: unstable ray o=(%a,%a,%a) d=(%a,%a,%a)\n", what, TNAME[ti], PREC[p], r->o[0],
                r->o[1], r->o[2], r->d[0], r->d[1], r->d[2]);
      }
    }
    const int X = FMT_PREC_EXACT;
    for (int p = 0; p < 3; p++) {
      if (n[p] == (size_t)-1) { ty->mismatch[p]++; ty->hitdiff[p]++; continue; }
      int same_hit = h[p].hit == h[X].hit && h[p].voxel == h[X].voxel;
      int same = same_hit && n[p] == n[X] && !memcmp(ra[p], ra[X], n[p] * sizeof **ra);
      if (!same) ty->mismatch[p]++;
      if (!same_hit) ty->hitdiff[p]++;
      if (!same && p == FMT_PREC_DOUBLE && ty->mismatch[p] <= 5)
        fprintf(stderr, "%s: %s: double != exact: o=(%a,%a,%a) d=(%a,%a,%a) hit %llx/%llx reads %zu/%zu\n", what,
                TNAME[ti], r->o[0], r->o[1], r->o[2], r->d[0], r->d[1], r->d[2], (unsigned long long)h[p].voxel,
                (unsigned long long)h[X].voxel, n[p], n[X]);
    }
  }
}

static double pick(const double *v, size_t n) { return v[t_randn(n)]; }

/* The structured rays of categories 1-5 for a scene of depth D whose
** interesting lattice points are pts (index space). */
static void structured(const tg_svo *s, const double (*pts)[3], size_t npts, tally *ty, const char *what) {
  const double N = (double)(1ull << tg_svo_depth(s));
  const double small[] = {-3, -2, -1, -0.0, 0.0, 1, 2, 3, 0.5, -0.5, 0.25};
  const double offs[] = {0, 0.5, -0.5, 0.25, 1, -1};
  for (size_t i = 0; i < npts; i++) {
    for (int rep = 0; rep < 200; rep++) {
      tg_ray r;
      double q[3];
      for (int a = 0; a < 3; a++) q[a] = pts[i][a] + pick(offs, sizeof offs / sizeof *offs);
      int cat = rep % 5;
      for (int a = 0; a < 3; a++) r.d[a] = pick(small, sizeof small / sizeof *small);
      if (r.d[0] == 0 && r.d[1] == 0 && r.d[2] == 0) r.d[rep % 3] = (rep & 1) ? -1.0 : 1.0;
      switch (cat) {
        case 0: /* 1: axis parallel with signed zeros, through q */
          for (int a = 0; a < 3; a++) r.d[a] = (a == rep % 3) ? ((rep & 8) ? -1.0 : 1.0) : ((rep & 16) ? -0.0 : 0.0);
          for (int a = 0; a < 3; a++) r.o[a] = q[a] - 4 * r.d[a];
          break;
        case 1: /* 2: origin on planes */
        case 2: /* 3: through the lattice point q (an edge or a corner) */
          for (int a = 0; a < 3; a++) r.o[a] = q[a] - (double)(1 + t_randn(6)) * r.d[a];
          break;
        case 3: /* 4: grazing: one zero component, origin on a face plane */
          r.d[rep % 3] = (rep & 4) ? -0.0 : 0.0;
          for (int a = 0; a < 3; a++) r.o[a] = q[a] - 3 * r.d[a];
          r.o[rep % 3] = floor(q[rep % 3]);
          if (r.d[0] == 0 && r.d[1] == 0 && r.d[2] == 0) r.d[(rep + 1) % 3] = 1;
          break;
        case 4: /* 5: starting on the root boundary or inside */
          for (int a = 0; a < 3; a++) r.o[a] = q[a];
          if (rep & 2) r.o[rep % 3] = (rep & 4) ? 0.0 : N;
          break;
      }
      cast_all(s, &r, ty, what);
    }
  }
}

static void report(const char *what, const tally *ty) {
  printf("%s: %lu rays; differ from exact (hit or reads / hit): float %lu / %lu, double %lu / %lu, fixed %lu / %lu\n",
         what, ty->rays, ty->mismatch[0], ty->hitdiff[0], ty->mismatch[1], ty->hitdiff[1], ty->mismatch[2],
         ty->hitdiff[2]);
  T_EQ_U64(ty->bad, 0);
  T_EQ_U64(ty->mismatch[FMT_PREC_DOUBLE], 0);
}

static void test_suite(void) {
  /* Scene A, depth 4: a 2x2x2 cluster at the centre, a wall at z = 3, and
  ** voxels in two opposite corners of the root. */
  uint64_t v[512];
  size_t n = 0;
  for (uint32_t x = 7; x <= 8; x++)
    for (uint32_t y = 7; y <= 8; y++)
      for (uint32_t z = 7; z <= 8; z++) v[n++] = fmt_morton_encode(x, y, z, 4);
  for (uint32_t x = 4; x < 12; x++)
    for (uint32_t y = 4; y < 12; y++) v[n++] = fmt_morton_encode(x, y, 3, 4);
  v[n++] = fmt_morton_encode(0, 0, 0, 4);
  v[n++] = fmt_morton_encode(15, 15, 15, 4);
  v[n++] = fmt_morton_encode(8, 2, 12, 4);
  tg_svo *s = build(v, n, 4);
  const double ptsA[][3] = {{7, 7, 7}, {8, 8, 8}, {9, 9, 9}, {8, 7, 9}, {4, 4, 3}, {12, 12, 4}, {0, 0, 0},
                            {16, 16, 16}, {1, 1, 1}, {8, 2, 12}, {8, 3, 13}, {7.5, 8, 3}};
  tally ty;
  memset(&ty, 0, sizeof ty);
  structured(s, ptsA, sizeof ptsA / sizeof *ptsA, &ty, "depth 4");
  report("depth 4", &ty);

  /* Scene B, depth 21: a 3x3x3 block at the centre and two voxels that
  ** touch it only at an edge and at a corner. */
  unsigned D = 21;
  uint32_t c = 1u << 20;
  n = 0;
  for (uint32_t x = c - 1; x <= c + 1; x++)
    for (uint32_t y = c - 1; y <= c + 1; y++)
      for (uint32_t z = c - 1; z <= c + 1; z++) v[n++] = fmt_morton_encode(x, y, z, D);
  v[n++] = fmt_morton_encode(c + 2, c + 2, c, D);
  v[n++] = fmt_morton_encode(c - 2, c - 2, c - 2, D);
  tg_svo *s21 = build(v, n, D);
  const double C = (double)c;
  const double ptsB[][3] = {{C - 1, C - 1, C - 1}, {C + 2, C + 2, C + 2}, {C, C, C}, {C + 2, C + 2, C},
                            {C - 1, C - 1, C + 1}, {C - 2, C - 1, C - 1}};
  memset(&ty, 0, sizeof ty);
  structured(s21, ptsB, sizeof ptsB / sizeof *ptsB, &ty, "depth 21");
  report("depth 21", &ty);

  /* 7. World scales: camera rays in a world whose root cube has edge
  ** 1e-6 and 1e6, looking at the depth-4 cluster's corner from lattice
  ** directions. */
  const double scales[] = {1e-6, 1e6};
  for (int si = 0; si < 2; si++) {
    double L = scales[si];
    tg_place pl = {{-0.5 * L, -0.5 * L, -0.5 * L}, L};
    memset(&ty, 0, sizeof ty);
    for (int k = 0; k < 40; k++) {
      tg_camera cam;
      memset(&cam, 0, sizeof cam);
      cam.projection = (k & 1) ? FMT_PROJ_ORTHO : FMT_PROJ_PERSPECTIVE;
      double dir[3] = {(double)((int)t_randn(5) - 2), (double)((int)t_randn(5) - 2), 3.0};
      for (int a = 0; a < 3; a++) {
        cam.target[a] = pl.origin[a] + L * (8.0 / 16.0); /* the cluster's centre corner */
        cam.eye[a] = cam.target[a] + L * dir[a];
      }
      cam.up[1] = 1;
      cam.fov = cam.projection == FMT_PROJ_ORTHO ? 0.25 * L : 30;
      for (unsigned py = 0; py < 16; py++)
        for (unsigned px = 0; px < 16; px++) {
          tg_ray r;
          tg_camera_ray(&cam, &pl, 4, 16, 16, px, py, &r);
          cast_all(s, &r, &ty, si ? "scale 1e6" : "scale 1e-6");
        }
    }
    report(si ? "world scale 1e6" : "world scale 1e-6", &ty);
  }
  tg_svo_free(s);
  tg_svo_free(s21);
}

/* An icosphere of radius R around c, subdivided `sub` times. */
static vox_mesh *icosphere(double R, const double c[3], int sub) {
  const double t = (1 + sqrt(5.0)) / 2;
  double base[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                        {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  uint32_t f0[20][3] = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                        {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                        {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  size_t nv = 12, nf = 20, cap_v = 12 * (size_t)pow(4, sub) + 12, cap_f = 20 * (size_t)pow(4, sub);
  double *V = malloc(cap_v * 3 * sizeof *V);
  uint32_t *F = malloc(cap_f * 3 * sizeof *F), *G = malloc(cap_f * 3 * sizeof *G);
  for (size_t i = 0; i < 12; i++) {
    double l = sqrt(base[i][0] * base[i][0] + base[i][1] * base[i][1] + base[i][2] * base[i][2]);
    for (int a = 0; a < 3; a++) V[3 * i + a] = base[i][a] / l;
  }
  memcpy(F, f0, sizeof f0);
  for (int s = 0; s < sub; s++) {
    size_t ng = 0;
    for (size_t f = 0; f < nf; f++) {
      uint32_t m[3];
      for (int e = 0; e < 3; e++) { /* midpoints (duplicated per face: joined by assimp-free arrays) */
        uint32_t a = F[3 * f + e], b = F[3 * f + (e + 1) % 3];
        double p[3], l = 0;
        for (int k = 0; k < 3; k++) { p[k] = V[3 * a + k] + V[3 * b + k]; l += p[k] * p[k]; }
        l = sqrt(l);
        /* reuse an existing identical vertex so the mesh stays closed */
        size_t j;
        for (j = 0; j < nv; j++)
          if (fabs(V[3 * j] - p[0] / l) < 1e-12 && fabs(V[3 * j + 1] - p[1] / l) < 1e-12 && fabs(V[3 * j + 2] - p[2] / l) < 1e-12) break;
        if (j == nv) { for (int k = 0; k < 3; k++) V[3 * nv + k] = p[k] / l; nv++; }
        m[e] = (uint32_t)j;
      }
      uint32_t a = F[3 * f], b = F[3 * f + 1], cc = F[3 * f + 2];
      uint32_t nt[4][3] = {{a, m[0], m[2]}, {b, m[1], m[0]}, {cc, m[2], m[1]}, {m[0], m[1], m[2]}};
      memcpy(G + 3 * ng, nt, sizeof nt);
      ng += 4;
    }
    memcpy(F, G, ng * 3 * sizeof *F);
    nf = ng;
  }
  for (size_t i = 0; i < nv; i++)
    for (int a = 0; a < 3; a++) V[3 * i + a] = c[a] + R * V[3 * i + a];
  vox_mesh *m = NULL;
  vox_error e;
  T_EQ_INT(vox_mesh_from_arrays(V, nv, F, nf, &m, &e), VOX_OK);
  free(V);
  free(F);
  free(G);
  return m;
}

static void test_watertight(void) {
  const double c[3] = {0.1, -0.2, 0.3};
  vox_mesh *m = icosphere(1.0, c, 3);
  if (!m) return;
  vox_opts o;
  vox_opts_default(&o);
  o.depth = 8;
  vox_scene *sc;
  vox_error e;
  if (!T_EQ_INT(vox_voxelize(m, &o, &sc, &e), VOX_OK)) return;
  uint64_t *codes;
  size_t n;
  T_EQ_INT(vox_scene_codes(sc, &codes, &n), VOX_OK);
  tg_svo *s = NULL;
  T_EQ_INT(tg_svo_build(codes, n, 8, &s), TG_OK);
  tg_place pl;
  vox_scene_root(sc, pl.origin, &pl.size);
  const double scale = 256.0 / pl.size;
  const unsigned long rays = 2000000;
  unsigned long leaks[4] = {0, 0, 0, 0};
  static uint64_t reads[8192];
  for (unsigned long i = 0; i < rays; i++) {
    /* An interior point at most 0.8 R from the centre, an outside point on
    ** a sphere of radius 3 R. */
    double q[3], p[3], lq = 0, lp = 0;
    do {
      lq = 0;
      for (int a = 0; a < 3; a++) { q[a] = 2 * ((double)(t_rand64() >> 11) / 9007199254740992.0) - 1; lq += q[a] * q[a]; }
    } while (lq > 0.64 || lq == 0);
    for (int a = 0; a < 3; a++) { p[a] = 2 * ((double)(t_rand64() >> 11) / 9007199254740992.0) - 1; lp += p[a] * p[a]; }
    lp = sqrt(lp);
    tg_ray r;
    double len = 0;
    for (int a = 0; a < 3; a++) {
      double P = c[a] + 3 * p[a] / lp, Q = c[a] + q[a];
      r.o[a] = (P - pl.origin[a]) * scale;
      r.d[a] = (Q - P) * scale;
      len += (Q - P) * (Q - P);
    }
    /* With d = Q - P (index scaled), the interior point is at t = 1. */
    (void)len;
    for (int pr = 0; pr < 3; pr++) {
      if (pr != FMT_PREC_DOUBLE && (i % 8)) continue; /* float and fixed on every 8th ray */
      tg_method mth = {FMT_TRAV_ORDERED, pr, 0};
      size_t nr;
      tg_hit h;
      if (tg_trace_ray(s, &mth, &r, reads, 8192, &nr, &h) != TG_OK) { leaks[pr]++; continue; }
      if (!h.hit || !(h.t <= 1.0)) leaks[pr]++;
    }
  }
  printf("watertight: %lu rays (double), %lu (float, fixed); leaks: double %lu, float %lu, fixed %lu\n", rays,
         rays / 8, leaks[FMT_PREC_DOUBLE], leaks[FMT_PREC_FLOAT], leaks[FMT_PREC_FIXED]);
  T_EQ_U64(leaks[FMT_PREC_DOUBLE], 0);
  free(codes);
  tg_svo_free(s);
  vox_scene_free(sc);
  vox_mesh_free(m);
}

int main(void) {
  test_suite();
  test_watertight();
  return t_done();
}
