/*
** bench_vox.c: speed of the surface voxelizer against the plain exact
** loop, in the same run (a benchmark, not a test: it is not registered
** with ctest and asserts nothing about time).
**
**   bench_vox [NAME|MESH] [DEPTH] [REPEATS]      default: bunny 10 3
**
** Baseline: every voxel of each triangle's integer bbox goes to the exact
** CGAL predicate (vox_exact_tri_box), one thread, into one brick table:
** the "plain CGAL loop".  Candidates: vox_voxelize with 1 and 2 threads.
** Prints the best of REPEATS wall times for each and the ratios to the
** baseline, and checks that all three produce the same voxel hash.
** Mesh loading, placement and file writing are outside the timings.
*/
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <time.h>

#include "fmt.h"
#include "vox.h"
#include "vox_cgal.h"
#include "vox_int.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The plain loop; returns the voxel hash. */
static uint64_t baseline(const double *u, const uint32_t *tris, size_t nt, unsigned D) {
  vox_btab tab;
  if (vox_btab_init(&tab, D)) exit(1);
  int32_t N = (int32_t)1 << D;
  for (size_t t = 0; t < nt; t++) {
    const double *a = u + 3 * (size_t)tris[3 * t], *b = u + 3 * (size_t)tris[3 * t + 1],
                 *c = u + 3 * (size_t)tris[3 * t + 2];
    int32_t r0[3], r1[3];
    for (int d = 0; d < 3; d++) {
      double lo = fmin(a[d], fmin(b[d], c[d])), hi = fmax(a[d], fmax(b[d], c[d]));
      r0[d] = (int32_t)fmax(0, ceil(lo) - 1);
      r1[d] = (int32_t)fmin(N - 1, floor(hi));
    }
    if (vox_exact_collinear(a, b, c)) continue;   /* none in the bench meshes */
    for (int32_t i = r0[0]; i <= r1[0]; i++)
      for (int32_t j = r0[1]; j <= r1[1]; j++)
        for (int32_t k = r0[2]; k <= r1[2]; k++)
          if (vox_exact_tri_box(a, b, c, i, j, k) &&
              vox_btab_set(&tab, (uint32_t)i, (uint32_t)j, (uint32_t)k))
            exit(1);
  }
  vox_btab *tp = &tab;
  vox_bset s;
  if (vox_bset_from_tabs(&tp, 1, D, &s)) exit(1);
  uint64_t h = vox_bset_hash(&s);
  vox_bset_clear(&s);
  vox_btab_free(&tab);
  return h;
}

int main(int argc, char **argv) {
  const char *arg = argc > 1 ? argv[1] : "bunny";
  unsigned D = argc > 2 ? (unsigned)atoi(argv[2]) : 10;
  int reps = argc > 3 ? atoi(argv[3]) : 3;
  vox_error e;
  char buf[300];
  vox_mesh *m = NULL;
  if (vox_mesh_open(arg, &m, &e)) {
    fprintf(stderr, "bench_vox: %s: %s\n", arg, vox_error_format(&e, buf, sizeof buf));
    return 1;
  }
  double lo[3], hi[3];
  vox_place p;
  vox_mesh_bbox(m, lo, hi);
  if (vox_place_fit(lo, hi, D, &p, &e)) {
    fprintf(stderr, "bench_vox: %s\n", vox_error_format(&e, buf, sizeof buf));
    return 1;
  }
  size_t nv = vox_mesh_vertex_count(m), nt = vox_mesh_triangle_count(m);
  double *u = malloc(3 * nv * sizeof *u);
  for (size_t i = 0; i < nv; i++) vox_place_to_index(&p, vox_mesh_vertices(m) + 3 * i, u + 3 * i);

  double best[3] = {1e30, 1e30, 1e30};
  uint64_t hash[3] = {0};
  for (int r = 0; r < reps; r++) {
    double t0 = now();
    hash[0] = baseline(u, vox_mesh_triangles(m), nt, D);
    best[0] = fmin(best[0], now() - t0);
    for (unsigned th = 1; th <= 2; th++) {
      vox_opts o;
      vox_opts_default(&o);
      o.depth = D;
      o.threads = th;
      vox_scene *s = NULL;
      t0 = now();
      if (vox_voxelize(m, &o, &s, &e)) return 1;
      best[th] = fmin(best[th], now() - t0);
      hash[th] = vox_scene_hash(s);
      vox_scene_free(s);
    }
  }
  printf("%s depth %u, %zu triangles, best of %d:\n", arg, D, nt, reps);
  printf("  plain exact loop, 1 thread  %7.3f s  1.00\n", best[0]);
  printf("  voxelize, 1 thread          %7.3f s  %.2f\n", best[1], best[0] / best[1]);
  printf("  voxelize, 2 threads         %7.3f s  %.2f\n", best[2], best[0] / best[2]);
  int same = hash[0] == hash[1] && hash[1] == hash[2];
  printf("  voxel hashes %s (%016llx)\n", same ? "agree" : "DIFFER", (unsigned long long)hash[1]);
  free(u);
  vox_mesh_free(m);
  return same ? 0 : 1;
}
