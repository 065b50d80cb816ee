/*
** bench_accuracy.c: what accuracy costs in time (issue 3, part 4).
**
**   bench_accuracy [--res WxH] [--depths 8,12,16,20] [--out FILE]
**
** For each octree depth, the bunny (Debian's libcgal-demo bunny00.off, via
** the voxelizer's catalogue) is voxelized at a fixed size of about 250
** voxels across, centred in a root cube of 2^D voxels, so that the voxel
** count stays the same while the coordinates grow: at depth 20 the bunny
** sits around index 2^19 and every plane time carries 20 bits of integer
** part.  The camera frames the bunny (default framing of tracegen.md) at
** 640x480.  For each precision (float, double, fixed, exact) every ray is
** cast on one thread with tg_trace_ray, and the run reports
**
**   Mrays/s                  rays per second of wall time,
**   hit differs from exact   % of rays whose hit voxel (or miss) differs,
**   reads differ from exact  % of rays whose read sequence differs.
**
** A Markdown table goes to stdout and, with --out, to FILE (atomically).
*/
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmt.h"
#include "tg.h"
#include "vox.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static const char *const PREC[] = {"float", "double", "fixed", "exact"};

int main(int argc, char **argv) {
  unsigned W = 640, H = 480, depths[8] = {8, 12, 16, 20}, nd = 4;
  const char *out = NULL;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--res") && i + 1 < argc) {
      if (sscanf(argv[++i], "%ux%u", &W, &H) != 2 || !W || !H || W > 8192 || H > 8192) {
        fprintf(stderr, "bench_accuracy: --res: '%s' is not WxH\n", argv[i]);
        return 2;
      }
    } else if (!strcmp(argv[i], "--depths") && i + 1 < argc) {
      nd = 0;
      char *save = NULL, buf[128];
      snprintf(buf, sizeof buf, "%s", argv[++i]);
      for (char *t = strtok_r(buf, ",", &save); t && nd < 8; t = strtok_r(NULL, ",", &save)) {
        unsigned d = (unsigned)atoi(t);
        if (d < 8 || d > 21) { fprintf(stderr, "bench_accuracy: --depths: %s is not in 8..21\n", t); return 2; }
        depths[nd++] = d;
      }
    } else if (!strcmp(argv[i], "--out") && i + 1 < argc) {
      out = argv[++i];
    } else {
      fprintf(stderr, "bench_accuracy: unknown or incomplete option '%s'\n", argv[i]);
      return 2;
    }
  }

  vox_mesh *mesh;
  vox_error ve;
  char msg[512];
  if (vox_mesh_open("bunny", &mesh, &ve)) {
    fprintf(stderr, "bench_accuracy: bunny: %s\n", vox_error_format(&ve, msg, sizeof msg));
    return 1;
  }
  size_t nv = vox_mesh_vertex_count(mesh), nt = vox_mesh_triangle_count(mesh);
  const double *V = vox_mesh_vertices(mesh);
  double lo[3], hi[3], ext = 0;
  vox_mesh_bbox(mesh, lo, hi);
  for (int a = 0; a < 3; a++) ext = hi[a] - lo[a] > ext ? hi[a] - lo[a] : ext;
  double *U = malloc(nv * 3 * sizeof *U);

  char *rep = NULL;
  size_t rep_n = 0;
  FILE *R = open_memstream(&rep, &rep_n);
  fprintf(R, "# What accuracy costs in time\n\n");
  fprintf(R, "Scene: the bunny voxelized about 250 voxels across at the centre of a 2^D root cube "
             "(so the voxel count stays put while coordinates grow); %ux%u rays, default framing, "
             "ordered traversal, one thread, `tg_trace_ray` per ray.\n\n", W, H);
  fprintf(R, "| depth | voxels | precision | Mrays/s | hit differs from exact | reads differ from exact |\n");
  fprintf(R, "|---:|---:|---|---:|---:|---:|\n");

  const size_t nrays = (size_t)W * H;
  uint64_t *reads[4];
  size_t *len[4];
  uint64_t *hitv[4];
  const size_t CAP = 1 << 16;
  for (int p = 0; p < 4; p++) {
    len[p] = malloc(nrays * sizeof *len[p]);
    hitv[p] = malloc(nrays * sizeof *hitv[p]);
    reads[p] = NULL;
  }
  uint64_t *buf = malloc(CAP * sizeof *buf);
  for (unsigned di = 0; di < nd; di++) {
    unsigned D = depths[di];
    double N = (double)(1ull << D), s = 250.0 / ext;
    for (size_t i = 0; i < nv; i++)
      for (int a = 0; a < 3; a++) U[3 * i + a] = N / 2 + (V[3 * i + a] - 0.5 * (lo[a] + hi[a])) * s;
    vox_opts o;
    vox_opts_default(&o);
    o.depth = D;
    vox_scene *sc;
    if (vox_voxelize_index(U, nv, vox_mesh_triangles(mesh), nt, &o, &sc, &ve)) {
      fprintf(stderr, "bench_accuracy: voxelize depth %u: %s\n", D, vox_error_format(&ve, msg, sizeof msg));
      return 1;
    }
    uint64_t *codes;
    size_t nc;
    if (vox_scene_codes(sc, &codes, &nc)) return 1;
    tg_svo *svo;
    if (tg_svo_build(codes, nc, D, &svo)) return 1;
    double blo[3], bhi[3];
    for (int a = 0; a < 3; a++) {
      blo[a] = N / 2 + (lo[a] - 0.5 * (lo[a] + hi[a])) * s;
      bhi[a] = N / 2 + (hi[a] - 0.5 * (lo[a] + hi[a])) * s;
    }
    tg_camera cam;
    tg_camera_default(blo, bhi, W, H, &cam);
    tg_place pl = {{0, 0, 0}, N};
    int order[4] = {FMT_PREC_EXACT, FMT_PREC_FLOAT, FMT_PREC_DOUBLE, FMT_PREC_FIXED};
    double rate[4];
    for (int oi = 0; oi < 4; oi++) {
      int p = order[oi];
      size_t total = 0, cap = 0;
      free(reads[p]);
      reads[p] = NULL;
      tg_method m = {FMT_TRAV_ORDERED, p, 0};
      double t0 = now();
      for (size_t k = 0; k < nrays; k++) {
        tg_ray r;
        tg_camera_ray(&cam, &pl, D, W, H, (unsigned)(k % W), (unsigned)(k / W), &r);
        size_t n = 0;
        tg_hit h;
        tg_status st = tg_trace_ray(svo, &m, &r, buf, CAP, &n, &h);
        if (st) { n = 0; h.hit = 0; h.voxel = UINT64_MAX; } /* e.g. fixed out of range */
        len[p][k] = n;
        hitv[p][k] = h.hit ? h.voxel : 0;
        if (total + n > cap) {
          cap = (cap ? cap * 2 : 1 << 20);
          while (cap < total + n) cap *= 2;
          reads[p] = realloc(reads[p], cap * sizeof **reads);
        }
        memcpy(reads[p] + total, buf, n * sizeof *buf);
        total += n;
      }
      rate[p] = (double)nrays / (now() - t0) / 1e6;
    }
    for (int p = 0; p < 4; p++) {
      size_t hd = 0, rdiff = 0, op = 0, ox = 0;
      for (size_t k = 0; k < nrays; k++) {
        if (hitv[p][k] != hitv[FMT_PREC_EXACT][k]) hd++;
        if (len[p][k] != len[FMT_PREC_EXACT][k] ||
            memcmp(reads[p] + op, reads[FMT_PREC_EXACT] + ox, len[p][k] * sizeof **reads))
          rdiff++;
        op += len[p][k];
        ox += len[FMT_PREC_EXACT][k];
      }
      fprintf(R, "| %u | %zu | %s | %.3f | %.4f%% | %.4f%% |\n", D, nc, PREC[p], rate[p],
              100.0 * (double)hd / (double)nrays, 100.0 * (double)rdiff / (double)nrays);
    }
    free(codes);
    tg_svo_free(svo);
    vox_scene_free(sc);
  }
  fprintf(R, "\nCommand: `build/bin/bench_accuracy%s%s`\n", out ? " --out " : "", out ? out : "");
  fclose(R);
  fputs(rep, stdout);
  if (out) {
    fmt_afile *af;
    fmt_error fe;
    if (fmt_afile_open(out, &af, &fe) || fwrite(rep, 1, rep_n, fmt_afile_stream(af)) != rep_n ||
        fmt_afile_commit(af, &fe)) {
      fprintf(stderr, "bench_accuracy: %s: %s\n", out, fmt_error_format(&fe, msg, sizeof msg));
      return 1;
    }
    fmt_afile_free(af);
  }
  free(rep);
  free(buf);
  free(U);
  for (int p = 0; p < 4; p++) { free(reads[p]); free(len[p]); free(hitv[p]); }
  vox_mesh_free(mesh);
  return 0;
}
