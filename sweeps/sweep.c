/*
** sweep.c: the design-space runner (build/bin/sweep).
**
**   sweep plan FILE [--cache DIR] [-o RESULTS.csv]
**   sweep run FILE [-j N] [-o RESULTS.csv] [--cache DIR] [--unit-rows] [--quiet]
**   sweep export FILE (--gnu-parallel | --slurm) -o DIR [--cache DIR] [-j N]
**   sweep job FILE (--scene KEY | --trace KEY) [-o PART.csv] [--cache DIR]
**   sweep merge RESULTS.csv... -o OUT.csv
**   sweep analyze RESULTS.csv -o DIR [analyze.py options]
**
** A sweep file (sweeps/sweep.md) is expanded into a plan (plan.c): scenes
** to voxelize, traces to capture, cache points to simulate.  `run` does the
** work with N workers:
**   1. load the results file (if any), repairing a tail cut by a crash, and
**      note which points are complete: those are skipped (resume);
**   2. voxelize every scene that a remaining point needs and that the
**      artifact cache does not hold (voxelize writes atomically);
**   3. for each trace with remaining points, in parallel: capture it with
**      tracegen unless cached, simulate all its remaining points in one
**      cachesim batch (cs_run_trace, in process), and append their rows to
**      the results file with one write() and an fsync.
** A progress bar (stderr, when a terminal) shows jobs, points and the ETA.
**
** The artifact cache (--cache, else $OCTRACE_CACHE, else
** $XDG_CACHE_HOME/octrace, else ~/.cache/octrace) holds scenes/KEY.vdb and
** traces/KEY.trace, named by content key, so sweeps share them; the tools'
** stderr of a failed step is kept in logs/KEY.log.
**
** `export` writes the same work as shell job lists for engines that exist:
** GNU parallel (locally or with --sshloginfile) or a Slurm array; each job
** is `sweep job`, which does step 2 or 3 for one scene or trace, writing
** rows to its own part file; `merge` unites the parts idempotently.
** `analyze` runs sweeps/analyze.py with Debian's /usr/bin/python3.
**
** Exit status: 0, 1 on bad input or a failed step, 2 on a bad command line.
** Every error is one line on stderr.
*/
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "cs.h"
#include "fmt.h"
#include "sw.h"
#include "sw_internal.h"

extern char **environ;

static const char *argv0 = "sweep";

/* Room for one error line that names two paths. */
#define SW_MSG (2 * PATH_MAX + 1024)

/* An error line (fmt_cli_fail: one line, whatever the arguments hold),
** then `code`. */
#define die(code, ...) fmt_cli_fail((code), argv0, __VA_ARGS__)

/* The synopsis; with `options`, what each command and option does
** (--help). */
static void usage(FILE *f, int options) {
  fputs("usage: sweep plan FILE [--cache DIR] [-o RESULTS.csv]\n"
        "       sweep run FILE [-j N] [-o RESULTS.csv] [--cache DIR] [--unit-rows] [--quiet]\n"
        "       sweep export FILE (--gnu-parallel | --slurm) -o DIR [--cache DIR] [-j N]\n"
        "       sweep job FILE (--scene KEY | --trace KEY) [-o PART.csv] [--cache DIR]\n"
        "       sweep merge RESULTS.csv... -o OUT.csv\n"
        "       sweep analyze RESULTS.csv -o DIR [analyze.py options]\n", f);
  if (!options) return;
  fputs("  FILE          a sweep file: factors, levels, responses (sweeps/sweep.md)\n"
        "  plan          print the job graph (scenes, traces, cache points), its\n"
        "                counts and estimates of trace bytes and time; with -o, how\n"
        "                many points that results file already holds\n"
        "  run           do it: voxelize, trace, simulate, appending rows to\n"
        "                RESULTS.csv (default NAME.csv, NAME the sweep's); a rerun\n"
        "                skips the points already there, even after kill -9\n"
        "  export        job lists for GNU parallel, or an sbatch --array script,\n"
        "                in DIR; each job is one `sweep job`\n"
        "  job           one scene or trace of the plan (KEY as export names it)\n"
        "  merge         unite results or part files; rows already there are kept\n"
        "                once, rows that disagree are an error\n"
        "  analyze       ANOVA, Kruskal-Wallis, figures and summary.md in DIR\n"
        "                (sweeps/analyze.py, through /usr/bin/python3)\n"
        "  -o PATH       plan, run: the results file; export: the directory of job\n"
        "                lists; job: its part file; merge: the united file\n"
        "  --gnu-parallel  export: a job list and driver for GNU parallel, locally or\n"
        "                over --sshloginfile\n"
        "  --slurm       export: an sbatch --array script\n"
        "  --scene KEY   job: the scene to voxelize\n"
        "  --trace KEY   job: the trace to capture and simulate\n"
        "  -j N          run: workers 1..64 (default: one per CPU); export, job:\n"
        "                threads for each tool (default 1)\n"
        "  --cache DIR   scenes and traces by content key, shared between sweeps\n"
        "                (default $OCTRACE_CACHE, else $XDG_CACHE_HOME/octrace, else\n"
        "                ~/.cache/octrace)\n"
        "  --unit-rows   rows per unit too, beside the rows of all units\n"
        "  --quiet       no progress bar and no closing summary on stderr\n", f);
}

/* posix_spawn takes char *const argv[]; the tools do not write to them. */
static char *mut(const char *s) { return (char *)(uintptr_t)s; }

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---------------------------------------------------------------------- */
/* Paths and tools                                                        */
/* ---------------------------------------------------------------------- */

static char tool_dir[PATH_MAX];      /* where sweep's sibling tools are */
static char cache_dir[PATH_MAX];     /* the artifact cache */

static int find_tools(void) {
  ssize_t n = readlink("/proc/self/exe", tool_dir, sizeof tool_dir - 1);
  if (n <= 0) return 0;
  tool_dir[n] = 0;
  char *slash = strrchr(tool_dir, '/');
  if (slash) *slash = 0;
  return 1;
}

static int mkdirs(const char *path) {
  char tmp[PATH_MAX];
  snprintf(tmp, sizeof tmp, "%s", path);
  for (char *p = tmp + 1; *p; p++)
    if (*p == '/') {
      *p = 0;
      if (mkdir(tmp, 0777) && errno != EEXIST) return -1;
      *p = '/';
    }
  return mkdir(tmp, 0777) && errno != EEXIST ? -1 : 0;
}

static int set_cache_dir(const char *opt) {
  const char *e;
  if (opt) snprintf(cache_dir, sizeof cache_dir, "%s", opt);
  else if ((e = getenv("OCTRACE_CACHE")) && *e) snprintf(cache_dir, sizeof cache_dir, "%s", e);
  else if ((e = getenv("XDG_CACHE_HOME")) && *e)
    snprintf(cache_dir, sizeof cache_dir, "%s/octrace", e);
  else if ((e = getenv("HOME")) && *e) snprintf(cache_dir, sizeof cache_dir, "%s/.cache/octrace", e);
  else return 0;
  char sub[PATH_MAX + 16];
  const char *subs[] = {"scenes", "traces", "logs"};
  for (int i = 0; i < 3; i++) {
    snprintf(sub, sizeof sub, "%s/%s", cache_dir, subs[i]);
    if (mkdirs(sub)) return 0;
  }
  return 1;
}

static void scene_path(const sw_scene *s, char *buf, size_t n) {
  snprintf(buf, n, "%s/scenes/%016" PRIx64 ".vdb", cache_dir, s->key);
}
static void trace_path(const sw_trace *t, char *buf, size_t n) {
  snprintf(buf, n, "%s/traces/%016" PRIx64 ".trace", cache_dir, t->key);
}
static int exists(const char *path) {
  struct stat st;
  return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

/* Run tool argv[0] (a name in tool_dir) with stdout and stderr to logs/
** KEY.log; on failure put the log's last line in msg.  Returns 0 on
** success. */
static int run_tool(char *const *argv, uint64_t key, char *msg, size_t n) {
  char exe[PATH_MAX + 64], log[PATH_MAX + 64];
  snprintf(exe, sizeof exe, "%s/%s", tool_dir, argv[0]);
  snprintf(log, sizeof log, "%s/logs/%016" PRIx64 ".log", cache_dir, key);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log, O_WRONLY | O_CREAT | O_TRUNC, 0666);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  pid_t pid;
  int rc = posix_spawn(&pid, exe, &fa, NULL, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc) {
    snprintf(msg, n, "cannot run %s: %s", exe, strerror(rc));
    return -1;
  }
  int status;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) { unlink(log); return 0; }
  char last[400] = "";
  FILE *f = fopen(log, "r");
  if (f) {
    char line[400];
    while (fgets(line, sizeof line, f)) snprintf(last, sizeof last, "%s", line);
    fclose(f);
  }
  last[strcspn(last, "\n")] = 0;
  if (WIFEXITED(status))
    snprintf(msg, n, "%s exited with %d: %s (log %s)", argv[0], WEXITSTATUS(status), last, log);
  else
    snprintf(msg, n, "%s killed by signal %d (log %s)", argv[0], WTERMSIG(status), log);
  return -1;
}

/* ---------------------------------------------------------------------- */
/* The steps                                                              */
/* ---------------------------------------------------------------------- */

typedef struct ctx {
  const sw_spec *spec;
  const sw_plan *plan;
  unsigned tool_threads;         /* --threads passed to voxelize and tracegen */
  const uint64_t *done;          /* complete points (sorted) */
  size_t ndone;
  int out_fd;                    /* the results file, O_APPEND */
  pthread_mutex_t lock;          /* out_fd, the counters, the queue */
  size_t next;                   /* next job of the queue */
  size_t *queue;                 /* job indices (scenes or traces) */
  size_t nqueue;
  size_t jobs_done, points_done, points_total;
  double t0;
  int progress;                  /* draw the bar */
  int unit_rows;                 /* --unit-rows: per-unit rows too */
  double t_trace, t_sim;         /* seconds spent in tracegen and in
                                    cachesim batches, summed over workers */
  int failed;                    /* a job failed: stop taking new ones */
  char err[SW_MSG];                 /* its message */
} ctx;

/* Step 2 for one scene. */
static int make_scene(ctx *c, const sw_scene *s, char *msg, size_t n) {
  char path[PATH_MAX + 64], depth[16], threads[16];
  scene_path(s, path, sizeof path);
  if (exists(path)) return 0;
  snprintf(depth, sizeof depth, "%u", s->depth);
  snprintf(threads, sizeof threads, "%u", c->tool_threads);
  char *argv[12];
  int k = 0;
  argv[k++] = "voxelize";
  argv[k++] = mut(s->scene);
  argv[k++] = "-d";
  argv[k++] = depth;
  argv[k++] = "-o";
  argv[k++] = path;
  argv[k++] = "--threads";
  argv[k++] = threads;
  argv[k++] = "--quiet";
  if (c->spec->solid) argv[k++] = "--solid";
  argv[k] = NULL;
  return run_tool(argv, s->key, msg, n);
}

/* Step 3a: capture trace t unless cached. */
static int make_trace(ctx *c, const sw_trace *t, char *msg, size_t n) {
  char path[PATH_MAX + 64], scene[PATH_MAX + 64], threads[16];
  trace_path(t, path, sizeof path);
  if (exists(path)) return 0;
  const sw_scene *s = &c->plan->scenes[t->scene];
  if (make_scene(c, s, msg, n)) return -1;
  scene_path(s, scene, sizeof scene);
  snprintf(threads, sizeof threads, "%u", c->tool_threads);
  char eye[96], tgt[96], up[96], fov[40];
  char *argv[40];
  int k = 0;
  argv[k++] = "tracegen";
  argv[k++] = scene;
  argv[k++] = "--res";
  argv[k++] = mut(t->level[SW_T_RES]);
  argv[k++] = "--tile";
  argv[k++] = mut(t->level[SW_T_TILE]);
  argv[k++] = "--units";
  argv[k++] = mut(t->level[SW_T_UNITS]);
  argv[k++] = "--assign";
  argv[k++] = mut(t->level[SW_T_ASSIGN]);
  argv[k++] = "--traversal";
  argv[k++] = mut(t->level[SW_T_TRAVERSAL]);
  argv[k++] = "--precision";
  argv[k++] = mut(t->level[SW_T_PRECISION]);
  const sw_camera *cam = t->camera;
  if (!cam->is_default) {
    snprintf(eye, sizeof eye, "%.17g,%.17g,%.17g", cam->eye[0], cam->eye[1], cam->eye[2]);
    snprintf(tgt, sizeof tgt, "%.17g,%.17g,%.17g", cam->target[0], cam->target[1], cam->target[2]);
    snprintf(up, sizeof up, "%.17g,%.17g,%.17g", cam->up[0], cam->up[1], cam->up[2]);
    snprintf(fov, sizeof fov, "%.17g", cam->fov);
    argv[k++] = "--eye";
    argv[k++] = eye;
    argv[k++] = "--target";
    argv[k++] = tgt;
    argv[k++] = "--up";
    argv[k++] = up;
    argv[k++] = cam->ortho ? "--ortho" : "--fov";
    argv[k++] = fov;
  }
  argv[k++] = "--threads";
  argv[k++] = threads;
  argv[k++] = "--quiet";
  argv[k++] = "-o";
  argv[k++] = path;
  argv[k] = NULL;
  return run_tool(argv, t->key, msg, n);
}

/* Write the CSV rows of the points pts[0..np) of trace t, simulated in run,
** to f: the rows of unit `all`, and with --unit-rows (c->unit_rows) also
** each unit's when there are several. */
static void write_rows(FILE *f, const ctx *c, const sw_trace *t, const sw_point *const *pts,
                       size_t np, const cs_run *run) {
  uint32_t units = (uint32_t)strtoul(t->level[SW_T_UNITS], NULL, 10);
  int per_unit = c->unit_rows && units > 1;
  for (size_t pi = 0; pi < np; pi++) {
    size_t nrows = 0;
    for (size_t i = 0; i < cs_run_result_count(run); i++) {
      const cs_result *r = cs_run_result(run, i);
      nrows += r->config == pi && (per_unit || r->unit == CS_UNIT_ALL);
    }
    for (size_t i = 0; i < cs_run_result_count(run); i++) {
      const cs_result *r = cs_run_result(run, i);
      if (r->config != pi || (!per_unit && r->unit != CS_UNIT_ALL)) continue;
      for (int k = 0; k < SW_T_NTRACE; k++) {
        cs_csv_field(f, t->level[k]);
        fputc(',', f);
      }
      cs_csv_field(f, t->camera->name);
      fputc(',', f);
      for (int k = 0; k < SW_C_NCACHE; k++) {
        cs_csv_field(f, pts[pi]->level[k]);
        fputc(',', f);
      }
      fprintf(f, "p%016" PRIx64 ",t%016" PRIx64 ",%zu,", pts[pi]->key, t->key, nrows);
      cs_csv_row(f, r, pts[pi]->config);
    }
  }
}

static int write_all(int fd, const char *buf, size_t n) {
  while (n) {
    ssize_t w = write(fd, buf, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return -1;
    buf += w;
    n -= (size_t)w;
  }
  return 0;
}

/* Step 3 for trace ti: capture, simulate the points not yet done, and
** append their rows (under the lock, one write, fsync). */
static int trace_job(ctx *c, size_t ti, int out_fd, fmt_decoder *dec, char *msg, size_t n) {
  const sw_plan *p = c->plan;
  const sw_trace *t = &p->traces[ti];
  size_t np = 0;
  const sw_point **pts = malloc(p->npoints * sizeof *pts);
  cs_config *cfg = malloc(p->npoints * sizeof *cfg);
  if (!pts || !cfg) { free(pts); free(cfg); snprintf(msg, n, "out of memory"); return -1; }
  for (size_t i = 0; i < p->npoints; i++)
    if (p->points[i].trace == ti && !sw_results_has(c->done, c->ndone, p->points[i].key))
      pts[np++] = &p->points[i];
  int rc = 0;
  if (!np) goto out;
  double ta = now();
  if ((rc = make_trace(c, t, msg, n))) goto out;
  double tb = now();
  for (size_t i = 0; i < np; i++) {
    sw_diag d;
    if (sw_point_config(c->spec, pts[i]->level, pts[i]->config, &cfg[i], &d)) {
      snprintf(msg, n, "%s", d.msg);
      rc = -1;
      goto out;
    }
  }
  char path[PATH_MAX + 64];
  trace_path(t, path, sizeof path);
  fmt_trace_reader *r;
  fmt_error fe;
  char eb[200];
  if (fmt_tr_open(path, &r, &fe)) {
    snprintf(msg, n, "%s: %s", path, fmt_error_format(&fe, eb, sizeof eb));
    rc = -1;
    goto out;
  }
  cs_run_opts o;
  cs_run_opts_default(&o);
  o.threads = c->tool_threads;
  o.decoder = dec;
  cs_run *run = NULL;
  cs_diag cd;
  if (cs_run_trace(r, cfg, np, &o, &run, &cd)) {
    snprintf(msg, n, "%s: %s", path, cd.msg);
    rc = -1;
  } else {
    char *buf = NULL;
    size_t len = 0;
    FILE *mf = open_memstream(&buf, &len);
    if (!mf) { snprintf(msg, n, "out of memory"); rc = -1; }
    else {
      write_rows(mf, c, t, pts, np, run);
      fclose(mf);
      pthread_mutex_lock(&c->lock);
      c->t_trace += tb - ta;
      c->t_sim += now() - tb;
      if (write_all(out_fd, buf, len) || fsync(out_fd)) {
        snprintf(msg, n, "cannot append to the results file: %s", strerror(errno));
        rc = -1;
      } else {
        c->points_done += np;
      }
      pthread_mutex_unlock(&c->lock);
      free(buf);
    }
  }
  cs_run_free(run);
  fmt_tr_free(r);
out:
  free(pts);
  free(cfg);
  return rc;
}

/* ---------------------------------------------------------------------- */
/* Workers and the progress bar                                           */
/* ---------------------------------------------------------------------- */

static void draw_progress(ctx *c, const char *stage, int final) {
  if (!c->progress) return;
  double el = now() - c->t0;
  double frac = c->nqueue ? (double)c->jobs_done / (double)c->nqueue : 1.0;
  double eta = frac > 0 ? el / frac - el : 0;
  int w = 30, fill = (int)(frac * w);
  fprintf(stderr, "\r%s [%.*s%*s] %zu/%zu jobs, %zu/%zu points, %.0fs, ETA %.0fs ", stage, fill,
          "##############################", w - fill, "", c->jobs_done, c->nqueue,
          c->points_done, c->points_total, el, eta);
  if (final) fputc('\n', stderr);
}

typedef struct work { ctx *c; int scenes; } work;

static void *worker(void *arg) {
  work *w = arg;
  ctx *c = w->c;
  /* One decoder per worker, reused from trace to trace (its buffers stay
  ** mapped: no page faults after the first trace). */
  fmt_decoder *dec = w->scenes ? NULL : fmt_decoder_create();
  for (;;) {
    pthread_mutex_lock(&c->lock);
    size_t j = c->failed || c->next >= c->nqueue ? SIZE_MAX : c->queue[c->next++];
    pthread_mutex_unlock(&c->lock);
    if (j == SIZE_MAX) break;
    char msg[SW_MSG] = "";
    int rc = w->scenes ? make_scene(c, &c->plan->scenes[j], msg, sizeof msg)
                       : trace_job(c, j, c->out_fd, dec, msg, sizeof msg);
    pthread_mutex_lock(&c->lock);
    if (rc && !c->failed) {
      c->failed = 1;
      snprintf(c->err, sizeof c->err, "%s", msg);
    }
    c->jobs_done++;
    draw_progress(c, w->scenes ? "scenes" : "traces", 0);
    pthread_mutex_unlock(&c->lock);
  }
  fmt_decoder_free(dec);
  return NULL;
}

static int run_queue(ctx *c, int scenes, unsigned jobs) {
  work w = {c, scenes};
  c->next = 0;
  c->jobs_done = 0;
  c->t0 = now();
  pthread_t tid[64];
  unsigned started = 0;
  for (unsigned i = 1; i < jobs && i < 64; i++)
    if (!pthread_create(&tid[started], NULL, worker, &w)) started++;
  worker(&w);
  for (unsigned i = 0; i < started; i++) pthread_join(tid[i], NULL);
  draw_progress(c, scenes ? "scenes" : "traces", 1);
  return c->failed;
}

/* ---------------------------------------------------------------------- */
/* Commands                                                               */
/* ---------------------------------------------------------------------- */

typedef struct opts {
  const char *file, *out, *cache;
  unsigned jobs;
  int quiet, gnu_parallel, slurm, unit_rows;
  const char *scene_key, *trace_key;
} opts;

static int load(const opts *o, sw_spec **spec, sw_plan **plan) {
  sw_diag d;
  if (sw_spec_load(o->file, spec, &d)) return die(1, "%s", d.msg);
  if (sw_plan_build(*spec, plan, &d)) return die(1, "%s", d.msg);
  return 0;
}

static unsigned ncores(void) {
  long n = sysconf(_SC_NPROCESSORS_ONLN);
  return n > 0 ? (unsigned)n : 1;
}

/* `plan`: the job graph, what is cached, and estimates. */
static int cmd_plan(const opts *o) {
  sw_spec *s;
  sw_plan *p;
  int rc = load(o, &s, &p);
  if (rc) return rc;
  size_t sc_cached = 0, tr_cached = 0;
  uint64_t rays = 0, rays_todo = 0;
  double est_bytes = 0, est_s = 0;
  char path[PATH_MAX + 64];
  for (size_t i = 0; i < p->nscenes; i++) {
    scene_path(&p->scenes[i], path, sizeof path);
    int have = exists(path);
    sc_cached += (size_t)have;
    /* Voxelizing costs about 0.7 s at depth 10 on 2 cores and grows 4x per
    ** depth (surface voxels). */
    if (!have) est_s += 0.7 / (double)(1u << (2 * (10 - (p->scenes[i].depth > 10 ? 10 : p->scenes[i].depth))));
  }
  for (size_t i = 0; i < p->ntraces; i++) {
    trace_path(&p->traces[i], path, sizeof path);
    int have = exists(path);
    tr_cached += (size_t)have;
    rays += p->traces[i].est_rays;
    unsigned depth = (unsigned)strtoul(p->traces[i].level[SW_T_DEPTH], NULL, 10);
    /* Reads per ray and trace bytes per read as measured on the thesis
    ** design (results/thesis: 2.1 reads a ray at depth 5 to 3.0 at 10) and
    ** results/accuracy/depth.md (0.008 B a read at depth 5, about 1.8x per
    ** depth); 6 Mrays/s with the trace (results/bench/tracegen.md). */
    double reads = (double)p->traces[i].est_rays * (1.1 + 0.19 * depth);
    est_bytes += reads * 0.008 * pow(1.8, (double)depth - 5.0);
    if (!have) { rays_todo += p->traces[i].est_rays; est_s += (double)p->traces[i].est_rays / 6e6; }
    est_s += reads / 50e6;       /* simulation, per trace batch */
  }
  size_t done_pts = 0;
  if (o->out) {
    uint64_t *done;
    size_t nd;
    sw_diag d;
    if (sw_results_load(o->out, 0, &done, &nd, NULL, &d) == SW_OK) {
      for (size_t i = 0; i < p->npoints; i++) done_pts += (size_t)sw_results_has(done, nd, p->points[i].key);
      free(done);
    }
  }
  printf("sweep %s (%s)\n", s->name, s->path);
  printf("  1. voxelize: %zu scenes (scene x depth), %zu cached\n", p->nscenes, sc_cached);
  printf("  2. tracegen: %zu traces, %zu cached, %" PRIu64 " rays (%" PRIu64 " to trace)\n",
         p->ntraces, tr_cached, rays, rays_todo);
  printf("  3. cachesim: %zu batches (one per trace), %zu points", p->ntraces, p->npoints);
  if (p->dropped) printf(", %zu left out by constraints", p->dropped);
  if (o->out) printf(", %zu already in %s", done_pts, o->out);
  printf("\n");
  printf("  estimate: %.1f MB of traces, %.0f s of work on one core (rough: 6 Mrays/s "
         "traced, 50 M reads/s simulated)\n", est_bytes / 1e6, est_s);
  printf("  cache: %s\n", cache_dir);
  sw_plan_free(p);
  sw_spec_free(s);
  return 0;
}

static int open_results(const char *path, int *fd) {
  int f = open(path, O_WRONLY | O_APPEND | O_CREAT, 0666);
  if (f < 0) return die(1, "%s: %s", path, strerror(errno));
  struct stat st;
  if (fstat(f, &st) == 0 && st.st_size == 0) {
    const char *h = sw_results_header();
    if (write_all(f, h, strlen(h)) || write_all(f, "\n", 1) || fsync(f)) {
      close(f);
      return die(1, "%s: %s", path, strerror(errno));
    }
  }
  *fd = f;
  return 0;
}

/* `run`: steps 1-3 of the essay. */
static int cmd_run(const opts *o) {
  sw_spec *s;
  sw_plan *p;
  int rc = load(o, &s, &p);
  if (rc) return rc;
  char defout[SW_NAME_MAX + 8];
  snprintf(defout, sizeof defout, "%s.csv", s->name);
  const char *out = o->out ? o->out : defout;
  ctx c;
  memset(&c, 0, sizeof c);
  c.spec = s;
  c.plan = p;
  c.unit_rows = o->unit_rows;
  unsigned jobs = o->jobs ? o->jobs : ncores();
  c.tool_threads = jobs >= ncores() ? 1 : ncores() / jobs;
  c.progress = !o->quiet && isatty(2);
  pthread_mutex_init(&c.lock, NULL);
  sw_diag d;
  size_t dropped = 0;
  uint64_t *done = NULL;                                               /* 1 */
  if (sw_results_load(out, 1, &done, &c.ndone, &dropped, &d)) {
    rc = die(1, "%s", d.msg);
    goto end;
  }
  c.done = done;
  if (dropped && !o->quiet)
    fprintf(stderr, "%s: dropped %zu rows of points an interrupted run left incomplete\n", out,
            dropped);
  if ((rc = open_results(out, &c.out_fd))) goto end;
  c.queue = malloc((p->nscenes + p->ntraces + 1) * sizeof *c.queue);
  uint8_t *need_scene = calloc(p->nscenes + 1, 1), *need_trace = calloc(p->ntraces + 1, 1);
  if (!c.queue || !need_scene || !need_trace) { rc = die(1, "out of memory"); goto end2; }
  for (size_t i = 0; i < p->npoints; i++) {
    if (sw_results_has(done, c.ndone, p->points[i].key)) continue;
    c.points_total++;
    need_trace[p->points[i].trace] = 1;
  }
  char path[PATH_MAX + 64];
  for (size_t i = 0; i < p->ntraces; i++) {
    trace_path(&p->traces[i], path, sizeof path);
    if (need_trace[i] && !exists(path)) need_scene[p->traces[i].scene] = 1;
  }
  c.nqueue = 0;                                                        /* 2 */
  for (size_t i = 0; i < p->nscenes; i++) if (need_scene[i]) c.queue[c.nqueue++] = i;
  double t0 = now();
  if (c.nqueue && run_queue(&c, 1, jobs)) { rc = die(1, "%s", c.err); goto end2; }
  double t_scenes = now() - t0;
  c.nqueue = 0;                                                        /* 3 */
  for (size_t i = 0; i < p->ntraces; i++) if (need_trace[i]) c.queue[c.nqueue++] = i;
  double t1 = now();
  if (c.nqueue && run_queue(&c, 0, jobs)) { rc = die(1, "%s", c.err); goto end2; }
  if (!o->quiet)
    fprintf(stderr, "sweep %s: %zu points written to %s (%zu already there); wall: voxelize "
            "%.1f s, traces %.1f s; in the trace jobs, summed over %u workers: tracegen "
            "%.1f s, cachesim %.1f s\n", s->name, c.points_done, out, c.ndone, t_scenes,
            now() - t1, jobs, c.t_trace, c.t_sim);
end2:
  free(need_scene);
  free(need_trace);
  close(c.out_fd);
end:
  free(c.queue);
  free(done);
  pthread_mutex_destroy(&c.lock);
  sw_plan_free(p);
  sw_spec_free(s);
  return rc;
}

/* `job`: one scene or one trace of the plan, as an exported job runs it. */
static int cmd_job(const opts *o) {
  sw_spec *s;
  sw_plan *p;
  int rc = load(o, &s, &p);
  if (rc) return rc;
  ctx c;
  memset(&c, 0, sizeof c);
  c.spec = s;
  c.plan = p;
  c.unit_rows = o->unit_rows;
  c.tool_threads = o->jobs ? o->jobs : 1;
  pthread_mutex_init(&c.lock, NULL);
  char msg[SW_MSG] = "";
  const char *want = o->scene_key ? o->scene_key : o->trace_key;
  uint64_t key = strtoull(want[0] == 's' || want[0] == 't' ? want + 1 : want, NULL, 16);
  int found = 0;
  if (o->scene_key) {
    for (size_t i = 0; i < p->nscenes && !found; i++)
      if (p->scenes[i].key == key) {
        found = 1;
        if (make_scene(&c, &p->scenes[i], msg, sizeof msg)) rc = die(1, "%s", msg);
      }
  } else {
    for (size_t i = 0; i < p->ntraces && !found; i++)
      if (p->traces[i].key == key) {
        found = 1;
        const char *out = o->out;
        char defout[64];
        if (!out) { snprintf(defout, sizeof defout, "t%016" PRIx64 ".csv", key); out = defout; }
        /* A part file is written whole or not at all: a temporary file,
        ** renamed when complete; a rerun of the job replaces it. */
        fmt_afile *af;
        fmt_error fe;
        char eb[200];
        if (fmt_afile_open(out, &af, &fe)) {
          rc = die(1, "%s: %s", out, fmt_error_format(&fe, eb, sizeof eb));
          break;
        }
        FILE *f = fmt_afile_stream(af);
        fprintf(f, "%s\n", sw_results_header());
        fflush(f);
        if (trace_job(&c, i, fileno(f), NULL, msg, sizeof msg)) rc = die(1, "%s", msg);
        else if (fmt_afile_commit(af, &fe)) rc = die(1, "%s: %s", out, fmt_error_format(&fe, eb, sizeof eb));
        fmt_afile_free(af);
      }
  }
  if (!found) rc = die(1, "%s: no %s with key %s in this sweep", o->file,
                       o->scene_key ? "scene" : "trace", want);
  pthread_mutex_destroy(&c.lock);
  sw_plan_free(p);
  sw_spec_free(s);
  return rc;
}

/* Quote s for a POSIX shell. */
static void shq(FILE *f, const char *s) {
  fputc('\'', f);
  for (; *s; s++) {
    if (*s == '\'') fputs("'\\''", f);
    else fputc(*s, f);
  }
  fputc('\'', f);
}

/* `export`: job lists for GNU parallel or a Slurm array. */
static int cmd_export(const opts *o) {
  sw_spec *s;
  sw_plan *p;
  int rc = load(o, &s, &p);
  if (rc) return rc;
  if (mkdirs(o->out) || (mkdir(o->out, 0777) && errno != EEXIST)) {
    rc = die(1, "%s: %s", o->out, strerror(errno));
    goto end;
  }
  char abs_file[PATH_MAX], abs_out[PATH_MAX], self[PATH_MAX + 16], path[PATH_MAX + 64];
  if (!realpath(o->file, abs_file) || !realpath(o->out, abs_out)) {
    rc = die(1, "%s: %s", o->file, strerror(errno));
    goto end;
  }
  snprintf(self, sizeof self, "%s/sweep", tool_dir);
  snprintf(path, sizeof path, "%s/parts", abs_out);
  mkdirs(path);
  const char *names[2] = {"scenes.txt", "traces.txt"};
  for (int which = 0; which < 2 && !rc; which++) {
    snprintf(path, sizeof path, "%s/%s", abs_out, names[which]);
    fmt_afile *af;
    fmt_error fe;
    char eb[200];
    if (fmt_afile_open(path, &af, &fe)) { rc = die(1, "%s: %s", path, fmt_error_format(&fe, eb, sizeof eb)); break; }
    FILE *f = fmt_afile_stream(af);
    size_t n = which ? p->ntraces : p->nscenes;
    for (size_t i = 0; i < n; i++) {
      shq(f, self);
      fputs(" job ", f);
      shq(f, abs_file);
      fputs(" --cache ", f);
      shq(f, cache_dir);
      if (which == 0) {
        fprintf(f, " --scene s%016" PRIx64 "\n", p->scenes[i].key);
      } else {
        fprintf(f, "%s --trace t%016" PRIx64 " -o ", o->unit_rows ? " --unit-rows" : "",
                p->traces[i].key);
        char part[PATH_MAX + 64];
        snprintf(part, sizeof part, "%s/parts/t%016" PRIx64 ".csv", abs_out, p->traces[i].key);
        shq(f, part);
        fputc('\n', f);
      }
    }
    if (fmt_afile_commit(af, &fe)) rc = die(1, "%s: %s", path, fmt_error_format(&fe, eb, sizeof eb));
    fmt_afile_free(af);
  }
  if (rc) goto end;
  /* The driver script. */
  snprintf(path, sizeof path, "%s/%s", abs_out, o->slurm ? "sweep.sbatch" : "run-parallel.sh");
  fmt_afile *af;
  fmt_error fe;
  char eb[200];
  if (fmt_afile_open(path, &af, &fe)) { rc = die(1, "%s: %s", path, fmt_error_format(&fe, eb, sizeof eb)); goto end; }
  FILE *f = fmt_afile_stream(af);
  if (o->slurm) {
    fprintf(f, "#!/bin/bash\n"
               "# Slurm array job for sweep '%s' (made by `sweep export --slurm`).\n"
               "# Submit: sbatch %s/sweep.sbatch   (after the scenes: see below)\n"
               "# Every task runs one line of traces.txt; a task voxelizes its scene if\n"
               "# no other task has (scenes are written atomically, so a race only\n"
               "# repeats work). To voxelize first: sbatch --array=0-%zu --wrap ... or run\n"
               "#   parallel < %s/scenes.txt\n"
               "# Afterwards: %s merge %s/parts/*.csv -o %s/results.csv\n"
               "#SBATCH --job-name=sweep-%s\n"
               "#SBATCH --array=0-%zu\n"
               "#SBATCH --cpus-per-task=1\n"
               "set -euo pipefail\n"
               "line=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" %s/traces.txt)\n"
               "eval \"$line\"\n",
            s->name, abs_out, p->nscenes ? p->nscenes - 1 : 0, abs_out, self, abs_out, abs_out,
            s->name, p->ntraces ? p->ntraces - 1 : 0, abs_out);
  } else {
    fprintf(f, "#!/bin/bash\n"
               "# GNU parallel driver for sweep '%s' (made by `sweep export --gnu-parallel`).\n"
               "# Run: bash %s/run-parallel.sh [parallel options], e.g. -j 8, or\n"
               "# --sshloginfile HOSTS (every host needs this build and the cache\n"
               "# directory on a shared file system, or run merge on copied parts).\n"
               "set -euo pipefail\n"
               "d=%s\n"
               "parallel --halt now,fail=1 \"$@\" < \"$d/scenes.txt\"\n"
               "parallel --halt now,fail=1 \"$@\" < \"$d/traces.txt\"\n",
            s->name, abs_out, abs_out);
    shq(f, self);
    fputs(" merge \"$d\"/parts/*.csv -o \"$d/results.csv\"\n", f);
  }
  if (fmt_afile_commit(af, &fe)) rc = die(1, "%s: %s", path, fmt_error_format(&fe, eb, sizeof eb));
  fmt_afile_free(af);
  if (!rc && !o->quiet)
    fprintf(stderr, "sweep %s: %zu scene jobs and %zu trace jobs in %s; run %s\n", s->name,
            p->nscenes, p->ntraces, abs_out, path);
end:
  sw_plan_free(p);
  sw_spec_free(s);
  return rc;
}

int main(int argc, char **argv) {
  if (argc < 2) { usage(stderr, 0); return 2; }
  const char *cmd = argv[1];
  if (!strcmp(cmd, "--help") || !strcmp(cmd, "-h")) { usage(stdout, 1); return 0; }
  static const char *const commands[] = {"plan", "run", "export", "job", "merge", "analyze"};
  int known = 0;
  for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
    known |= !strcmp(cmd, commands[i]);
  if (!known) return die(2, "unknown command '%s' (plan, run, export, job, merge, analyze)", cmd);
  if (!find_tools()) return die(1, "cannot find the octrace tools (/proc/self/exe)");
  if (!strcmp(cmd, "analyze")) {
    /* Debian's numpy, scipy, statsmodels and matplotlib load only in
    ** /usr/bin/python3, whatever python3 comes first on PATH. */
    char script[PATH_MAX];
    snprintf(script, sizeof script, "%s/sweeps/analyze.py", OCTRACE_SOURCE_DIR);
    char **av = calloc((size_t)argc + 2, sizeof *av);
    if (!av) return die(1, "out of memory");
    av[0] = "/usr/bin/python3";
    av[1] = script;
    for (int i = 2; i < argc; i++) av[i] = argv[i];
    execv(av[0], av);
    return die(1, "cannot run %s %s: %s", av[0], script, strerror(errno));
  }
  opts o;
  memset(&o, 0, sizeof o);
  const char **inputs = calloc((size_t)argc, sizeof *inputs);
  size_t ninputs = 0;
  if (!inputs) return die(1, "out of memory");
  for (int i = 2; i < argc; i++) {
    const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
#define NEED() do { if (!v) { free(inputs); return die(2, "%s needs a value", a); } i++; } while (0)
    if (!strcmp(a, "-o")) { NEED(); o.out = v; }
    else if (!strcmp(a, "--cache")) { NEED(); o.cache = v; }
    else if (!strcmp(a, "-j") || !strcmp(a, "--jobs")) {
      NEED();
      char *end;
      unsigned long j = strtoul(v, &end, 10);
      if (*end || j < 1 || j > 64) { free(inputs); return die(2, "-j: '%s' is not in 1..64", v); }
      o.jobs = (unsigned)j;
    } else if (!strcmp(a, "--quiet")) o.quiet = 1;
    else if (!strcmp(a, "--unit-rows")) o.unit_rows = 1;
    else if (!strcmp(a, "--gnu-parallel")) o.gnu_parallel = 1;
    else if (!strcmp(a, "--slurm")) o.slurm = 1;
    else if (!strcmp(a, "--scene")) { NEED(); o.scene_key = v; }
    else if (!strcmp(a, "--trace")) { NEED(); o.trace_key = v; }
    else if (a[0] == '-' && a[1]) { free(inputs); return die(2, "unknown option '%s' (see --help)", a); }
    else inputs[ninputs++] = a;
#undef NEED
  }
  int rc;
  if (!strcmp(cmd, "merge")) {
    if (!ninputs || !o.out) rc = die(2, "merge needs RESULTS.csv... and -o OUT.csv");
    else {
      sw_diag d;
      size_t rows;
      rc = sw_results_merge(inputs, ninputs, o.out, &rows, &d) ? die(1, "%s", d.msg) : 0;
      if (!rc && !o.quiet) fprintf(stderr, "sweep merge: %zu rows to %s\n", rows, o.out);
    }
    free(inputs);
    return rc;
  }
  if (ninputs != 1) {
    free(inputs);
    return die(2, "%s needs one sweep FILE, not %zu (see --help)", cmd, ninputs);
  }
  o.file = inputs[0];
  free(inputs);
  if (!set_cache_dir(o.cache)) return die(1, "cannot make the artifact cache directory (set --cache or OCTRACE_CACHE)");
  if (!strcmp(cmd, "plan")) return cmd_plan(&o);
  if (!strcmp(cmd, "run")) return cmd_run(&o);
  if (!strcmp(cmd, "job")) {
    if (!o.scene_key == !o.trace_key) return die(2, "job needs one of --scene KEY and --trace KEY");
    return cmd_job(&o);
  }
  if (!strcmp(cmd, "export")) {
    if (o.gnu_parallel == o.slurm) return die(2, "export needs one of --gnu-parallel and --slurm");
    if (!o.out) return die(2, "export needs -o DIR");
    return cmd_export(&o);
  }
  return 2; /* not reached: each of commands[] returned above */
}
