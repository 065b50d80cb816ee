/*
** voxelize.c: the command-line voxelizer.
**
**   voxelize MESH|NAME -d D -o scene.vdb [--solid] [--threads N]
**            [--max-voxels N] [--quiet]
**   voxelize --list
**
** MESH is any file assimp reads (OFF, OBJ, PLY, STL, DAE, glTF, ...); NAME
** is a catalogue entry (voxelize --list).  The output is the scene file of
** formats/voxel/scene_vdb.md, written atomically.
**
** Exit status: 0 on success; 1 when the input or a value is bad (unreadable
** or empty mesh, unknown name, depth outside 1..21, threads outside
** 0..64, a scene estimated above --max-voxels, output cannot be written);
** 2 on a usage error (unknown option, missing or malformed argument).
** Every failure prints one line "voxelize: <file or arg>: <problem>" on
** stderr and leaves no output file.
**
** This is the only file of the module that prints.  Its steps:
**   1. parse the arguments;
**   2. resolve and load the mesh (vox_mesh_open);
**   3. voxelize (vox_voxelize);
**   4. write (vox_scene_write);
**   5. report (unless --quiet): one summary line on stdout, and a warning
**      on stderr when a solid fill met an open mesh.
*/
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "fmt.h"
#include "vox.h"

static const char usage_text[] =
    "usage: voxelize MESH|NAME -d D -o OUT.vdb [--solid] [--threads N] [--max-voxels N]\n"
    "                [--quiet]\n"
    "       voxelize --list\n"
    "  MESH          mesh file read by assimp (OFF, OBJ, PLY, STL, DAE, glTF, ...)\n"
    "  NAME          catalogue scene, see --list\n"
    "  -d, --depth D octree depth 1..21: the root cube holds 2^D voxels per axis\n"
    "  -o, --output  output scene file (formats/voxel/scene_vdb.md)\n"
    "  --solid       also fill the interior (closed meshes)\n"
    "  --threads N   worker threads, 0 = one per CPU (default 0); output is the same\n"
    "  --max-voxels N  refuse, before any work, a scene estimated (from the mesh's\n"
    "                area) above N voxels, about 17 bytes of memory each while it is\n"
    "                built; 0 = no limit (default 536870912 = 2^29)\n"
    "  --quiet       print nothing on success\n"
    "  --list        print the catalogue and exit\n";

static int fail(int code, const char *who, const char *problem) {
  return fmt_cli_fail(code, "voxelize", "%s: %s", who, problem);
}

/* A library failure; a refused size also says how to lift the limit. */
static int fail_err(const char *who, const vox_error *e) {
  char buf[512];
  const char *hint =
      e->status == VOX_E_LIMIT ? " (--max-voxels N raises the limit, 0 removes it)" : "";
  return fmt_cli_fail(1, "voxelize", "%s: %s%s", who, vox_error_format(e, buf, sizeof buf), hint);
}

/* Strict unsigned decimal: digits only, no sign, nothing above max. */
static int parse_u64(const char *s, uint64_t max, uint64_t *v) {
  if (!*s) return 0;
  uint64_t r = 0;
  for (; *s; s++) {
    if (*s < '0' || *s > '9') return 0;
    if (r > (max - (uint64_t)(*s - '0')) / 10) return 0;
    r = r * 10 + (uint64_t)(*s - '0');
  }
  *v = r;
  return 1;
}

/* The same, at most 2^32 - 1. */
static int parse_uint(const char *s, unsigned long *v) {
  uint64_t r;
  if (!parse_u64(s, 0xffffffffu, &r)) return 0;
  *v = (unsigned long)r;
  return 1;
}

static int list_catalog(void) {
  printf("%-10s %9s  %-18s %s\n", "name", "triangles", "package", "source");
  for (size_t i = 0; i < vox_catalog_count(); i++) {
    const vox_catalog_entry *e = vox_catalog_get(i);
    struct stat sb;
    int have = stat(e->file, &sb) == 0;
    printf("%-10s %9u  %-18s %s%s%s%s%s%s\n", e->name, (unsigned)e->triangles,
           e->package, e->file, e->member ? ":" : "", e->member ? e->member : "",
           e->node ? "#" : "", e->node ? e->node : "", have ? "" : "  (not installed)");
    printf("%-10s %s\n", "", e->what);
  }
  return 0;
}

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
  /* 1. */
  enum { OPT_SOLID = 256, OPT_THREADS, OPT_MAX_VOXELS, OPT_QUIET, OPT_LIST, OPT_HELP };
  static const struct option longopts[] = {
      {"depth", required_argument, NULL, 'd'},
      {"output", required_argument, NULL, 'o'},
      {"solid", no_argument, NULL, OPT_SOLID},
      {"threads", required_argument, NULL, OPT_THREADS},
      {"max-voxels", required_argument, NULL, OPT_MAX_VOXELS},
      {"quiet", no_argument, NULL, OPT_QUIET},
      {"list", no_argument, NULL, OPT_LIST},
      {"help", no_argument, NULL, OPT_HELP},
      {NULL, 0, NULL, 0}};
  vox_opts o;
  vox_opts_default(&o);
  const char *out = NULL, *depth_arg = NULL;
  int quiet = 0, list = 0, c;
  unsigned long v;
  char who[64];
  opterr = 0;
  while ((c = getopt_long(argc, argv, ":d:o:", longopts, NULL)) != -1) {
    switch (c) {
    case 'd':
      depth_arg = optarg;
      snprintf(who, sizeof who, "--depth %.40s", optarg);
      if (!parse_uint(optarg, &v)) return fail(2, who, "not a number");
      if (v < 1 || v > VOX_MAX_DEPTH) return fail(1, who, "depth outside 1..21");
      o.depth = (unsigned)v;
      break;
    case 'o': out = optarg; break;
    case OPT_SOLID: o.solid = 1; break;
    case OPT_THREADS:
      snprintf(who, sizeof who, "--threads %.40s", optarg);
      if (!parse_uint(optarg, &v)) return fail(2, who, "not a number");
      if (v > VOX_MAX_THREADS) return fail(1, who, "threads outside 0..64");
      o.threads = (unsigned)v;
      break;
    case OPT_MAX_VOXELS:
      snprintf(who, sizeof who, "--max-voxels %.40s", optarg);
      if (!parse_u64(optarg, UINT64_MAX, &o.max_voxels)) return fail(2, who, "not a number");
      break;
    case OPT_QUIET: quiet = 1; break;
    case OPT_LIST: list = 1; break;
    case OPT_HELP: fputs(usage_text, stdout); return 0;
    case ':':
      return fail(2, argv[optind - 1], "option needs an argument");
    default:
      return fail(2, argv[optind - 1], "unknown option (see --help)");
    }
  }
  if (list) return list_catalog();
  if (optind >= argc) return fail(2, "MESH|NAME", "missing (see --help)");
  if (optind + 1 < argc) return fail(2, argv[optind + 1], "unexpected argument");
  if (!depth_arg) return fail(2, "--depth", "missing (see --help)");
  if (!out) return fail(2, "-o", "missing output file (see --help)");
  const char *in = argv[optind];

  /* 2. */
  double t0 = now();
  vox_error err;
  vox_mesh *m = NULL;
  if (vox_mesh_open(in, &m, &err)) return fail_err(in, &err);
  double t1 = now();

  /* 3. */
  vox_scene *s = NULL;
  vox_status st = vox_voxelize(m, &o, &s, &err);
  vox_mesh_free(m);
  if (st) return fail_err(in, &err);
  double t2 = now();

  /* 4. */
  if (vox_scene_write(s, out, &err)) {
    vox_scene_free(s);
    return fail_err(out, &err);
  }

  /* 5. */
  if (!quiet) {
    vox_stats stt;
    vox_scene_stats(s, &stt);
    if (stt.open_scanlines)
      (void)fmt_cli_fail(0, "voxelize", "%s: warning: mesh not closed: %" PRIu64
                         " scanlines with an odd crossing count (not filled from outside)",
                         in, stt.open_scanlines);
    double t3 = now();
    printf("%s: depth %u, %" PRIu64 " triangles (%" PRIu64 " degenerate), %" PRIu64
           " voxels%s, hash %016" PRIx64 ", %u threads, %.3f s (load %.3f, voxelize "
           "%.3f, write %.3f)\n",
           out, o.depth, stt.triangles, stt.degenerate, vox_scene_voxel_count(s),
           o.solid ? " (solid)" : "", vox_scene_hash(s), stt.threads, t3 - t0, t1 - t0,
           t2 - t1, t3 - t2);
  }
  vox_scene_free(s);
  return 0;
}
