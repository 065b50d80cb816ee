/*
** tracegen.c: the capture tool.
**
**   tracegen SCENE.vdb [--res WxH] [--tile T] [--units K]
**            [--assign block|interleave|octant]
**            [--traversal ordered|thesis|restart|shortstack:N]
**            [--precision float|double|fixed|exact]
**            [--eye x,y,z --target x,y,z --up x,y,z --fov DEG | --ortho H]
**            [-o OUT.trace] [--image OUT.exr] [--preview OUT.png [--heat]]
**            [--threads N] [--zstd-level L] [--quiet]
**
** Reads a scene written by voxelize, builds the SVO, renders every pixel
** with the chosen traversal, and writes the node-access trace, the EXR
** image and the PNG preview (each atomically: a failed run leaves none of
** them half written).  Without -o it renders without writing a trace, which
** is how the speed benchmark measures the caster alone.  A progress bar
** goes to stderr when it is a terminal; --quiet turns it off.
**
** Defaults: 640x480, 2x2 tiles, one unit, block assignment, ordered
** traversal, double precision, the default framing of tracegen.md.
** Exit status: 0 on success, 1 on a bad input file or a failure, 2 on a bad
** command line.  Every error is one line on stderr naming what is wrong.
*/
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "fmt.h"
#include "img.h"
#include "tg.h"
#include "vox.h"

static const char *argv0 = "tracegen";

/* The synopsis; with `options`, what each option does and its default
** (--help). */
static void usage(FILE *f, int options) {
  fputs("usage: tracegen SCENE.vdb [--res WxH] [--tile T] [--units K]\n"
        "                [--assign block|interleave|octant]\n"
        "                [--traversal ordered|thesis|restart|shortstack:N]\n"
        "                [--precision float|double|fixed|exact]\n"
        "                [--eye x,y,z --target x,y,z --up x,y,z --fov DEG | --ortho H]\n"
        "                [-o OUT.trace] [--image OUT.exr] [--preview OUT.png [--heat]]\n"
        "                [--threads N] [--zstd-level L] [--quiet]\n", f);
  if (!options) return;
  fputs("  SCENE.vdb     scene written by voxelize\n"
        "  --res WxH     image size in pixels, one ray each (default 640x480)\n"
        "  --tile T      T x T screen tiles, pixels in raster order inside (default 2)\n"
        "  --units K     execution units, each with its own caches (default 1)\n"
        "  --assign A    tiles to units: block (a rectangle of tiles each), interleave\n"
        "                (tile t to unit t mod K), octant (a read of node m to unit\n"
        "                (m & 7) mod K) (default block)\n"
        "  --traversal   ordered (front to back, stops at the nearest voxel), thesis\n"
        "                (the thesis's Algorithm 2), restart (stackless), shortstack:N\n"
        "                (a stack of N, restarting when it runs out) (default ordered)\n"
        "  --precision   plane times in float, double, fixed (integer) or exact\n"
        "                (rationals, slow: the oracle) (default double)\n"
        "  --eye, --target, --up x,y,z\n"
        "                a pinhole camera, all three together, in the mesh's units\n"
        "                (default: framing the whole mesh, looking down -z)\n"
        "  --fov DEG     vertical field of view in (0, 180) (default 40)\n"
        "  --ortho H     orthographic instead, H the view height in the mesh's units\n"
        "  -o OUT.trace  write the node-access trace (formats/trace_container.md);\n"
        "                without it the rays are cast and counted only\n"
        "  --image OUT.exr    Z, hit voxel, reads, unit per pixel (formats/image/images.md)\n"
        "  --preview OUT.png  shaded voxels\n"
        "  --heat        the preview as a heat map of the reads per pixel instead\n"
        "  --threads N   worker threads, 0 = one per CPU (default 0); output is the same\n"
        "  --zstd-level L  the trace's zstd level 1..22 (default 9)\n"
        "  --quiet       no progress bar (the summary lines on stdout stay)\n", f);
}

/* A usage error line (fmt_cli_fail: one line, whatever the arguments
** hold), then exit status 2. */
#define bad_arg(...) fmt_cli_fail(2, argv0, __VA_ARGS__)

static int parse_uint(const char *s, unsigned long lo, unsigned long hi, unsigned *out) {
  char *end;
  errno = 0;
  unsigned long v = strtoul(s, &end, 10);
  if (errno || end == s || *end || s[0] == '-' || s[0] == '+' || v < lo || v > hi) return 0;
  *out = (unsigned)v;
  return 1;
}

static int parse_double(const char *s, double *out) {
  char *end;
  errno = 0;
  double v = strtod(s, &end);
  if (errno || end == s || *end || !isfinite(v)) return 0;
  *out = v;
  return 1;
}

static int parse_vec3(const char *s, double v[3]) {
  char buf[256];
  if (strlen(s) >= sizeof buf) return 0;
  strcpy(buf, s);
  char *save = NULL, *tok = strtok_r(buf, ",", &save);
  for (int i = 0; i < 3; i++) {
    if (!tok || !parse_double(tok, &v[i])) return 0;
    tok = strtok_r(NULL, ",", &save);
  }
  return tok == NULL;
}

/* Names of the enumerations, in enum order (fmt.h). */
static const char *const ASSIGN[] = {"block", "interleave", "octant"};
static const char *const TRAVERSAL[] = {"ordered", "thesis", "restart", "shortstack"};
static const char *const PRECISION[] = {"float", "double", "fixed", "exact"};

static int lookup(const char *s, const char *const *names, int n) {
  for (int i = 0; i < n; i++)
    if (!strcmp(s, names[i])) return i;
  return -1;
}

/* ------------------------------------------------------------ progress */

typedef struct progress {
  int on;
  double t0, last;
  pthread_mutex_t mu;
} progress;

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void on_progress(void *user, uint64_t done, uint64_t total) {
  progress *p = user;
  if (!p->on) return;
  pthread_mutex_lock(&p->mu);
  double t = now();
  if (t - p->last >= 0.1 || done == total) {
    p->last = t;
    double el = t - p->t0, rate = el > 0 ? (double)done / el : 0;
    double eta = rate > 0 ? (double)(total - done) / rate : 0;
    int w = 30, fill = total ? (int)((double)w * (double)done / (double)total) : w;
    fprintf(stderr, "\r[%.*s%*s] %5.1f%% %llu/%llu rays %.2f Mrays/s ETA %.0fs ", fill,
            "##############################", w - fill, "", total ? 100.0 * (double)done / (double)total : 100.0,
            (unsigned long long)done, (unsigned long long)total, rate / 1e6, eta);
    fflush(stderr);
  }
  pthread_mutex_unlock(&p->mu);
}

/* ---------------------------------------------------------------- main */

int main(int argc, char **argv) {
  const char *scene_path = NULL, *out = NULL, *exr = NULL, *png = NULL;
  tg_config cfg;
  memset(&cfg, 0, sizeof cfg);
  cfg.width = 640;
  cfg.height = 480;
  cfg.tile = 2;
  cfg.units = 1;
  cfg.assign = FMT_ASSIGN_BLOCK;
  cfg.method.traversal = FMT_TRAV_ORDERED;
  cfg.method.precision = FMT_PREC_DOUBLE;
  int have_eye = 0, have_target = 0, have_up = 0, have_fov = 0, heat = 0, quiet = 0;
  double ortho = 0;
  int zlevel = 0;
  tg_camera cam;
  memset(&cam, 0, sizeof cam);

  /* 1. The command line. */
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    const char *v = i + 1 < argc ? argv[i + 1] : NULL;
#define NEED() do { if (!v) return bad_arg("%s needs a value", a); i++; } while (0)
    if (!strcmp(a, "--res")) {
      NEED();
      const char *x = strchr(v, 'x');
      char w[32];
      if (!x || (size_t)(x - v) >= sizeof w) return bad_arg("--res: '%s' is not WxH", v);
      memcpy(w, v, (size_t)(x - v));
      w[x - v] = 0;
      if (!parse_uint(w, 1, 65536, &cfg.width) || !parse_uint(x + 1, 1, 65536, &cfg.height))
        return bad_arg("--res: '%s' is not WxH with sides in 1..65536", v);
    } else if (!strcmp(a, "--tile")) {
      NEED();
      if (!parse_uint(v, 1, 65536, &cfg.tile)) return bad_arg("--tile: '%s' is not in 1..65536", v);
    } else if (!strcmp(a, "--units")) {
      NEED();
      if (!parse_uint(v, 1, FMT_MAX_UNITS, &cfg.units)) return bad_arg("--units: '%s' is not in 1..65535", v);
    } else if (!strcmp(a, "--assign")) {
      NEED();
      if ((cfg.assign = lookup(v, ASSIGN, 3)) < 0) return bad_arg("--assign: unknown assignment '%s' (block, interleave, octant)", v);
    } else if (!strcmp(a, "--traversal")) {
      NEED();
      if (!strncmp(v, "shortstack:", 11)) {
        cfg.method.traversal = FMT_TRAV_SHORTSTACK;
        if (!parse_uint(v + 11, 1, 65535, &cfg.method.stack)) return bad_arg("--traversal: '%s': N must be in 1..65535", v);
      } else if ((cfg.method.traversal = lookup(v, TRAVERSAL, 3)) < 0) {
        return bad_arg("--traversal: unknown traversal '%s' (ordered, thesis, restart, shortstack:N)", v);
      }
    } else if (!strcmp(a, "--precision")) {
      NEED();
      if ((cfg.method.precision = lookup(v, PRECISION, 4)) < 0) return bad_arg("--precision: unknown precision '%s' (float, double, fixed, exact)", v);
    } else if (!strcmp(a, "--eye")) {
      NEED();
      if (!parse_vec3(v, cam.eye)) return bad_arg("--eye: '%s' is not x,y,z", v);
      have_eye = 1;
    } else if (!strcmp(a, "--target")) {
      NEED();
      if (!parse_vec3(v, cam.target)) return bad_arg("--target: '%s' is not x,y,z", v);
      have_target = 1;
    } else if (!strcmp(a, "--up")) {
      NEED();
      if (!parse_vec3(v, cam.up)) return bad_arg("--up: '%s' is not x,y,z", v);
      have_up = 1;
    } else if (!strcmp(a, "--fov")) {
      NEED();
      if (!parse_double(v, &cam.fov) || !(cam.fov > 0 && cam.fov < 180)) return bad_arg("--fov: '%s' is not in (0, 180) degrees", v);
      have_fov = 1;
    } else if (!strcmp(a, "--ortho")) {
      NEED();
      if (!parse_double(v, &ortho) || !(ortho > 0)) return bad_arg("--ortho: view height '%s' must be > 0", v);
    } else if (!strcmp(a, "-o")) {
      NEED();
      out = v;
    } else if (!strcmp(a, "--image")) {
      NEED();
      exr = v;
    } else if (!strcmp(a, "--preview")) {
      NEED();
      png = v;
    } else if (!strcmp(a, "--heat")) {
      heat = 1;
    } else if (!strcmp(a, "--threads")) {
      NEED();
      if (!parse_uint(v, 0, 256, &cfg.threads)) return bad_arg("--threads: '%s' is not in 0..256", v);
    } else if (!strcmp(a, "--zstd-level")) {
      NEED();
      unsigned l;
      if (!parse_uint(v, 1, 22, &l)) return bad_arg("--zstd-level: '%s' is not in 1..22", v);
      zlevel = (int)l;
    } else if (!strcmp(a, "--quiet")) {
      quiet = 1;
    } else if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
      usage(stdout, 1);
      return 0;
    } else if (a[0] == '-') {
      return bad_arg("unknown option '%s' (see --help)", a);
    } else if (scene_path) {
      return bad_arg("more than one scene ('%s' and '%s')", scene_path, a);
    } else {
      scene_path = a;
    }
#undef NEED
  }
  if (argc < 2) { usage(stderr, 0); return 2; }
  if (!scene_path) return bad_arg("no scene file given (see --help)");
  if (have_fov && ortho > 0) return bad_arg("--fov and --ortho exclude each other");
  if ((have_eye || have_target || have_up) && !(have_eye && have_target && have_up))
    return bad_arg("--eye, --target and --up go together");
  if (heat && !png) return bad_arg("--heat needs --preview");
  if (!tg_method_supported(&cfg.method)) /* every pair is, in this build */
    return bad_arg("traversal %s with precision %s is not supported by this build",
                   cfg.method.traversal == FMT_TRAV_SHORTSTACK ? "shortstack" : TRAVERSAL[cfg.method.traversal],
                   PRECISION[cfg.method.precision]);

  /* Probe the image destinations now, so that a bad path fails before the
  ** render rather than after the trace is written. */
  const char *probe[2] = {exr, png};
  for (int k = 0; k < 2; k++) {
    if (!probe[k]) continue;
    fmt_afile *af;
    fmt_error pe;
    char pm[256];
    if (fmt_afile_open(probe[k], &af, &pe)) {
      return fmt_cli_fail(1, argv0, "%s: %s", probe[k], fmt_error_format(&pe, pm, sizeof pm));
    }
    fmt_afile_free(af); /* never committed: leaves nothing */
  }

  /* 2. The scene and its SVO.  From here on every exit goes through
  ** `done`, which frees what was made. */
  vox_scene *scene = NULL;
  tg_svo *svo = NULL;
  fmt_trace_writer *w = NULL;
  img_frame *frame = NULL;
  int rc = 1;
  vox_error ve;
  char msg[512];
  if (vox_scene_open(scene_path, &scene, &ve)) {
    (void)fmt_cli_fail(1, argv0, "%s: %s", scene_path, vox_error_format(&ve, msg, sizeof msg));
    goto done;
  }
  unsigned D = vox_scene_depth(scene);
  /* The octree from the voxels' parents, read off the scene's bricks: on
  ** bunny at depth 10 that is 0.9 M parents instead of 3.6 M voxel codes,
  ** and a load a third faster, most of it page faults saved (svo_build_s
  ** times both steps). */
  uint64_t *parents;
  uint8_t *pmasks;
  size_t nparents;
  double tb = now();
  if (vox_scene_parents(scene, &parents, &pmasks, &nparents)) {
    (void)fmt_cli_fail(1, argv0, "%s: out of memory reading the voxels", scene_path);
    goto done;
  }
  tg_status ts = tg_svo_build_parents(parents, pmasks, nparents, D, &svo);
  double build_s = now() - tb;
  free(parents);
  free(pmasks);
  if (ts) {
    (void)fmt_cli_fail(1, argv0, "%s: building the octree: %s", scene_path, tg_strerror(ts));
    goto done;
  }
  vox_scene_root(scene, cfg.place.origin, &cfg.place.size);

  /* 3. The camera: as given, or the default framing of the mesh's box. */
  double lo[3], hi[3];
  vox_scene_mesh_bbox(scene, lo, hi);
  if (!(hi[0] > lo[0] || hi[1] > lo[1] || hi[2] > lo[2]))
    for (int k = 0; k < 3; k++) { lo[k] = cfg.place.origin[k]; hi[k] = lo[k] + cfg.place.size; }
  if (have_eye) {
    cam.projection = FMT_PROJ_PERSPECTIVE;
    if (!have_fov) cam.fov = 40.0;
  } else {
    double keep = cam.fov;
    tg_camera_default(lo, hi, cfg.width, cfg.height, &cam);
    if (have_fov) cam.fov = keep;
  }
  if (ortho > 0) {
    cam.projection = FMT_PROJ_ORTHO;
    cam.fov = ortho;
  }
  const char *what;
  if (tg_camera_check(&cam, &what)) {
    rc = bad_arg("camera: %s", what);
    goto done;
  }
  cfg.camera = cam;

  /* Scene name: the catalogue name, or the file name without .vdb. */
  char scene_name[FMT_NAME_MAX + 1];
  const char *src = vox_scene_source(scene);
  const char *base = strrchr(src && *src ? src : scene_path, '/');
  base = base ? base + 1 : (src && *src ? src : scene_path);
  snprintf(scene_name, sizeof scene_name, "%s", base);
  char *dot = strrchr(scene_name, '.');
  if (dot && dot != scene_name) *dot = 0;

  /* 4. The trace writer. */
  fmt_error fe;
  if (out) {
    fmt_trace_header h;
    fmt_trace_header_init(&h);
    snprintf(h.scene, sizeof h.scene, "%s", scene_name);
    snprintf(h.creator, sizeof h.creator, "octrace tracegen %s", OCTRACE_VERSION);
    h.depth = D;
    h.voxel_hash = vox_scene_hash(scene);
    h.voxel_count = vox_scene_voxel_count(scene);
    memcpy(h.root_origin, cfg.place.origin, sizeof h.root_origin);
    h.root_size = cfg.place.size;
    h.width = cfg.width;
    h.height = cfg.height;
    h.tile = cfg.tile;
    h.units = cfg.units;
    h.assign = (uint8_t)cfg.assign;
    h.traversal = (uint8_t)cfg.method.traversal;
    h.traversal_param = (uint16_t)(cfg.method.traversal == FMT_TRAV_SHORTSTACK ? cfg.method.stack : 0);
    h.precision = (uint8_t)cfg.method.precision;
    h.projection = (uint8_t)cam.projection;
    memcpy(h.eye, cam.eye, sizeof h.eye);
    memcpy(h.target, cam.target, sizeof h.target);
    memcpy(h.up, cam.up, sizeof h.up);
    h.fov = cam.fov;
    fmt_write_opts o;
    fmt_write_opts_default(&o);
    if (zlevel) o.zstd_level = zlevel;
    if (fmt_tw_create(out, &h, &o, &w, &fe)) {
      (void)fmt_cli_fail(1, argv0, "%s: %s", out, fmt_error_format(&fe, msg, sizeof msg));
      goto done;
    }
    const char *s = vox_scene_source_file(scene);
    if (s && *s) fmt_tw_meta(w, "scene.source", s);
    fmt_tw_meta(w, "scene.file", scene_path);
  }

  /* 5. The frame. */
  tg_frame tf;
  memset(&tf, 0, sizeof tf);
  if (exr || png) {
    if (img_frame_create(cfg.width, cfg.height, &frame)) {
      (void)fmt_cli_fail(1, argv0, "out of memory for a %ux%u frame", cfg.width, cfg.height);
      goto done;
    }
    tf.z = frame->z;
    tf.hit_x = frame->hit_x;
    tf.hit_y = frame->hit_y;
    tf.hit_z = frame->hit_z;
    tf.reads = frame->reads;
    tf.unit = frame->unit;
    tf.face = frame->face;
  }

  /* 6. Render. */
  progress pg;
  pg.on = !quiet && isatty(2);
  pg.t0 = pg.last = now();
  pthread_mutex_init(&pg.mu, NULL);
  tg_stats st;
  fmt_status wst;
  ts = tg_render(svo, &cfg, w, frame ? &tf : NULL, on_progress, &pg, &st, &wst);
  if (pg.on) fputc('\n', stderr);
  if (ts) {
    if (ts == TG_E_TRACE) (void)fmt_cli_fail(1, argv0, "%s: %s", out, fmt_strerror(wst));
    else (void)fmt_cli_fail(1, argv0, "render failed: %s", tg_strerror(ts));
    goto done;
  }
  if (w && fmt_tw_close(w, &fe)) {
    (void)fmt_cli_fail(1, argv0, "%s: %s", out, fmt_error_format(&fe, msg, sizeof msg));
    goto done;
  }

  /* 7. Images. */
  rc = 0;
  if (frame) {
    img_meta m;
    img_meta_init(&m);
    memcpy(m.eye, cam.eye, sizeof m.eye);
    memcpy(m.target, cam.target, sizeof m.target);
    memcpy(m.up, cam.up, sizeof m.up);
    m.fov = cam.fov;
    m.projection = cam.projection == FMT_PROJ_ORTHO ? IMG_PROJ_ORTHO : IMG_PROJ_PERSPECTIVE;
    snprintf(m.scene, sizeof m.scene, "%s", scene_name);
    m.depth = (int32_t)D;
    m.tile = (int32_t)cfg.tile;
    m.units = (int32_t)cfg.units;
    if (cfg.method.traversal == FMT_TRAV_SHORTSTACK)
      snprintf(m.traversal, sizeof m.traversal, "shortstack:%u", cfg.method.stack);
    else
      snprintf(m.traversal, sizeof m.traversal, "%s", TRAVERSAL[cfg.method.traversal]);
    snprintf(m.precision, sizeof m.precision, "%s", PRECISION[cfg.method.precision]);
    img_error ie;
    if (exr && img_exr_write(exr, frame, &m, &ie)) {
      (void)fmt_cli_fail(1, argv0, "%s: %s", exr, img_error_format(&ie, msg, sizeof msg));
      rc = 1;
    }
    img_png_opts po;
    img_png_opts_default(&po);
    if (heat) po.mode = IMG_PNG_HEAT;
    if (png && !rc && img_png_write(png, frame, &m, &po, &ie)) {
      (void)fmt_cli_fail(1, argv0, "%s: %s", png, img_error_format(&ie, msg, sizeof msg));
      rc = 1;
    }
  }

  /* 8. Summary. */
  printf("scene: %s (depth %u, %llu voxels, %llu internal nodes)\n", scene_name, D,
         (unsigned long long)tg_svo_voxels(svo), (unsigned long long)tg_svo_nodes(svo));
  printf("svo_build_s: %.3f\n", build_s);
  printf("svo_bytes_per_node: %.2f\n", tg_svo_nodes(svo) ? (double)tg_svo_bytes(svo) / (double)tg_svo_nodes(svo) : 0.0);
  printf("rays: %llu\nhits: %llu\nreads: %llu\n", (unsigned long long)st.rays, (unsigned long long)st.hits,
         (unsigned long long)st.reads);
  printf("render_s: %.3f\nmrays_per_s: %.3f\n", st.seconds, st.seconds > 0 ? (double)st.rays / st.seconds / 1e6 : 0.0);
  if (out) printf("trace: %s\n", out);
  if (exr && !rc) printf("image: %s\n", exr);
  if (png && !rc) printf("preview: %s\n", png);
done:
  fmt_tw_free(w);
  img_frame_free(frame);
  tg_svo_free(svo);
  vox_scene_free(scene);
  return rc;
}
