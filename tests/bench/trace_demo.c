/*
** trace_demo.c: the trace round-trip demo (the quick start's main job until
** tracegen lands).
**
**   trace_demo [-d DEPTH] [--res WxH] [--tile T] -o FILE
**
** Renders the synthetic sphere-shell scene of synth.h with the ordered
** traversal (defaults: depth 10, 640x480, 2x2 tiles, one unit), writes every
** node read to FILE with the trace writer, then reads FILE back, decodes
** every chunk and checks each ray against a second rendering.  Prints what
** it wrote and whether the round trip matched; `traceinfo FILE` shows the
** rest.  Exit 0 when it matched, 1 on any failure, 2 on a bad command line.
*/
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmt.h"
#include "synth.h"

static int parse_uint(const char *s, unsigned lo, unsigned hi, unsigned *out) {
  char *end;
  errno = 0;
  unsigned long v = strtoul(s, &end, 10);
  if (errno || end == s || *end || s[0] == '-' || v < lo || v > hi) return 0;
  *out = (unsigned)v;
  return 1;
}

int main(int argc, char **argv) {
  unsigned depth = 10, width = 640, height = 480, tile = 2;
  const char *out = NULL;
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
    if ((!strcmp(a, "-d") || !strcmp(a, "--depth")) && v) {
      if (!parse_uint(v, 1, 21, &depth)) { fprintf(stderr, "trace_demo: --depth: '%s' is not in 1..21\n", v); return 2; }
      i++;
    } else if (!strcmp(a, "--res") && v) {
      char *x = strchr(v, 'x');
      char w[16];
      if (!x || (size_t)(x - v) >= sizeof w) { fprintf(stderr, "trace_demo: --res: '%s' is not WxH\n", v); return 2; }
      memcpy(w, v, (size_t)(x - v));
      w[x - v] = 0;
      if (!parse_uint(w, 1, 16384, &width) || !parse_uint(x + 1, 1, 16384, &height)) {
        fprintf(stderr, "trace_demo: --res: '%s' is not WxH with sides in 1..16384\n", v);
        return 2;
      }
      i++;
    } else if (!strcmp(a, "--tile") && v) {
      if (!parse_uint(v, 1, 16384, &tile)) { fprintf(stderr, "trace_demo: --tile: '%s' is not in 1..16384\n", v); return 2; }
      i++;
    } else if (!strcmp(a, "-o") && v) {
      out = v;
      i++;
    } else {
      fprintf(stderr, "trace_demo: unknown or incomplete option '%s'\n"
              "usage: trace_demo [-d DEPTH] [--res WxH] [--tile T] -o FILE\n", a);
      return 2;
    }
  }
  if (!out) { fprintf(stderr, "usage: trace_demo [-d DEPTH] [--res WxH] [--tile T] -o FILE\n"); return 2; }

  /* 1. Render and write. */
  syn_scene *s = syn_create(depth, width, height);
  if (!s) { fprintf(stderr, "trace_demo: out of memory\n"); return 1; }
  const syn_info *in = syn_get_info(s);
  fmt_trace_header h;
  fmt_trace_header_init(&h);
  snprintf(h.scene, sizeof h.scene, "synthetic-sphere-shell");
  snprintf(h.creator, sizeof h.creator, "octrace trace_demo %s", OCTRACE_VERSION);
  h.depth = depth;
  h.voxel_count = 0; /* not computed: it costs a full scan at deep levels */
  memcpy(h.root_origin, in->root_origin, sizeof h.root_origin);
  h.root_size = in->root_size;
  h.width = width;
  h.height = height;
  h.tile = tile;
  memcpy(h.eye, in->eye, sizeof h.eye);
  memcpy(h.target, in->target, sizeof h.target);
  memcpy(h.up, in->up, sizeof h.up);
  h.fov = in->fov;
  fmt_trace_writer *w;
  fmt_error e;
  char msg[256];
  if (fmt_tw_create(out, &h, NULL, &w, &e)) {
    fprintf(stderr, "trace_demo: %s: %s\n", out, fmt_error_format(&e, msg, sizeof msg));
    return 1;
  }
  size_t cap = 4096;
  uint64_t *codes = malloc(cap * sizeof *codes);
  syn_tiles it;
  unsigned px, py;
  syn_tiles_init(&it, width, height, tile);
  while (syn_tiles_next(&it, &px, &py)) {
    int hit;
    size_t n = syn_ray(s, px, py, codes, cap, &hit);
    if (n > cap) {
      cap = n;
      uint64_t *g = realloc(codes, cap * sizeof *codes);
      if (!g) { fprintf(stderr, "trace_demo: out of memory\n"); free(codes); fmt_tw_free(w); return 1; }
      codes = g;
      n = syn_ray(s, px, py, codes, cap, &hit);
    }
    fmt_status st = fmt_tw_ray(w, 0, codes, n, hit);
    if (st) { fprintf(stderr, "trace_demo: %s: %s\n", out, fmt_strerror(st)); fmt_tw_free(w); return 1; }
  }
  fmt_status st = fmt_tw_close(w, &e);
  fmt_tw_free(w);
  if (st) { fprintf(stderr, "trace_demo: %s: %s\n", out, fmt_error_format(&e, msg, sizeof msg)); return 1; }

  /* 2. Read back and compare with a second rendering. */
  fmt_trace_reader *r;
  if (fmt_tr_open(out, &r, &e)) { fprintf(stderr, "trace_demo: %s: %s\n", out, fmt_error_format(&e, msg, sizeof msg)); return 1; }
  fmt_decoder *d = fmt_decoder_create();
  syn_tiles_init(&it, width, height, tile);
  uint64_t rays = 0, bad = 0;
  for (size_t i = 0; i < fmt_tr_chunk_count(r); i++) {
    fmt_chunk c;
    if (fmt_tr_decode(r, i, d, &c, &e)) { fprintf(stderr, "trace_demo: %s: %s\n", out, fmt_error_format(&e, msg, sizeof msg)); return 1; }
    for (uint32_t k = 0; k < c.ray_count; k++, rays++) {
      int hit;
      syn_tiles_next(&it, &px, &py);
      size_t n = syn_ray(s, px, py, codes, cap, &hit);
      if (n != c.ray_start[k + 1] - c.ray_start[k] || memcmp(codes, c.codes + c.ray_start[k], n * sizeof *codes)) bad++;
    }
  }
  const fmt_unit_stats *t = fmt_tr_total_stats(r);
  printf("trace_demo: wrote %s: depth %u, %ux%u rays in %ux%u tiles, %llu reads, %.3f bytes/read\n",
         out, depth, width, height, tile, tile, (unsigned long long)t->accesses,
         t->accesses ? (double)fmt_tr_file_size(r) / (double)t->accesses : 0.0);
  printf("trace_demo: round trip: %llu of %llu rays identical%s\n",
         (unsigned long long)(rays - bad), (unsigned long long)rays, bad ? " - MISMATCH" : "");
  fmt_decoder_free(d);
  fmt_tr_free(r);
  free(codes);
  syn_free(s);
  return bad || rays != (uint64_t)width * height ? 1 : 0;
}
