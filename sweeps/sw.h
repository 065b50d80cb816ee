/*
** sw.h: the public interface of octrace's sweep runner (prefix sw_).
**
** A sweep is a factorial design over the capture (scene, depth, resolution,
** tiles, units, ...) and the caches (preset, lines, ways, policy, ...).
** This header has four parts:
**
**   1. Status codes and diagnostics (sw_strerror, sw_diag).
**   2. The sweep specification: what a sweep file says (sweeps/sweep.md),
**      parsed by sw_spec_load() into an sw_spec.
**   3. The plan: the spec expanded into scenes, traces and cache points,
**      each with its content key (sw_plan_build()).
**   4. Results files: the long-form CSV the runner appends to, its repair
**      after a crash, and the idempotent merge of files from many hosts.
**
** Nothing here prints or exits; opaque handles come in create/free pairs
** and every free accepts NULL.
*/
#ifndef OCTRACE_SW_H
#define OCTRACE_SW_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------ */
/* 1. Status codes                                                          */
/* ------------------------------------------------------------------------ */

typedef enum sw_status {
  SW_OK = 0,
  SW_E_NOMEM,        /* out of memory */
  SW_E_ARG,          /* invalid argument */
  SW_E_IO,           /* a file could not be read or written */
  SW_E_SYNTAX,       /* the sweep file is not well-formed YAML */
  SW_E_KEY,          /* an unknown, repeated or missing key */
  SW_E_VALUE,        /* a value of the wrong kind or out of range */
  SW_E_EMPTY,        /* an empty factor list, or a design with no point */
  SW_E_TOOL,         /* a tool (voxelize, tracegen, cachesim) failed */
  SW_E_RESULTS       /* a results file is malformed */
} sw_status;

const char *sw_strerror(sw_status s);

typedef struct sw_diag {
  sw_status status;
  char msg[512];                 /* one line: "FILE:LINE: problem" or "problem" */
} sw_diag;

/* ------------------------------------------------------------------------ */
/* 2. The sweep specification                                               */
/* ------------------------------------------------------------------------ */

#define SW_NAME_MAX 63

/* One camera pose: `default` (tracegen's default framing), or an explicit
** pinhole or orthographic camera. */
typedef struct sw_camera {
  char name[SW_NAME_MAX + 1];    /* the level's name in the results */
  int is_default;                /* 1: tracegen's default framing */
  int ortho;                     /* 1: orthographic (fov = view height) */
  double eye[3], target[3], up[3];
  double fov;                    /* degrees (perspective) or world units */
} sw_camera;

/* A factor: a list of levels, each a string as written in the file
** ("1920x1080", "full", "thesis"), normalized (sweep.md); cameras are
** kept apart. */
typedef struct sw_factor {
  char **v;                      /* levels, in file order */
  size_t n;                      /* >= 1 */
} sw_factor;

/* A constraint "A OP B" between two cache or trace factors, or a factor
** and an integer (sweep.md).  Points that break one are left out. */
typedef struct sw_constraint {
  char lhs[SW_NAME_MAX + 1], rhs[SW_NAME_MAX + 1];
  char op[3];                    /* <, <=, >, >=, ==, != */
  char text[160];                /* as written, for messages */
} sw_constraint;

/* Trace factors, in the order they appear in keys and CSV columns. */
enum {
  SW_T_SCENE, SW_T_DEPTH, SW_T_RES, SW_T_TILE, SW_T_UNITS, SW_T_ASSIGN,
  SW_T_TRAVERSAL, SW_T_PRECISION, SW_T_NTRACE          /* camera apart */
};
/* Cache factors. */
enum {
  SW_C_PRESET, SW_C_LINES, SW_C_WAYS, SW_C_POLICY, SW_C_LINE_NODES, SW_C_INDEX,
  SW_C_NCACHE
};

/* The factor names as written in a sweep file and as CSV columns:
** sw_trace_factor_name(SW_T_RES) is "res". */
const char *sw_trace_factor_name(int i);
const char *sw_cache_factor_name(int i);

typedef struct sw_spec {
  char name[SW_NAME_MAX + 1];    /* `name:` of the file */
  char path[1024];               /* the file it came from */
  sw_factor trace[SW_T_NTRACE];  /* trace factors (defaults filled in) */
  sw_camera *camera;             /* camera poses, >= 1 */
  size_t ncamera;
  sw_factor cache[SW_C_NCACHE];  /* cache factors (defaults filled in) */
  char **override_spec;          /* per-level overrides, each in the compact
                                    form of cachesim --level ("0-3:infinite") */
  size_t noverride;
  char **responses;              /* response columns named by the file */
  size_t nresponses;
  sw_constraint *constraints;
  size_t nconstraints;
  int solid;                     /* voxelize --solid (default 0) */
} sw_spec;

/* Read and check a sweep file.  Defaults for absent factors: depth 8, res
** 640x480, tile 2, units 1, assign block, traversal ordered, precision
** double, camera default; preset thesis, lines 4096, ways full, policy
** lru, line_nodes 1, index low.  `scene` has no default. */
sw_status sw_spec_load(const char *path, sw_spec **out, sw_diag *diag);
/* The same on text in memory (name is used in messages). */
sw_status sw_spec_parse(const char *text, size_t len, const char *name, sw_spec **out,
                        sw_diag *diag);
void sw_spec_free(sw_spec *s);

/* ------------------------------------------------------------------------ */
/* 3. The plan                                                              */
/* ------------------------------------------------------------------------ */

typedef struct sw_scene {        /* voxelize once per (scene, depth) */
  char scene[256];               /* catalogue name or mesh path */
  unsigned depth;
  uint64_t key;                  /* content key (sweep.md, "Keys") */
} sw_scene;

typedef struct sw_trace {        /* tracegen once per trace key */
  size_t scene;                  /* index into the plan's scenes */
  const char *level[SW_T_NTRACE]; /* the factor levels (owned by the spec) */
  const sw_camera *camera;
  uint64_t key;
  uint64_t est_rays;             /* width * height */
} sw_trace;

typedef struct sw_point {        /* one cache design point of one trace */
  size_t trace;                  /* index into the plan's traces */
  const char *level[SW_C_NCACHE]; /* the cache factor levels */
  uint64_t key;                  /* hash of the trace key and the cache point */
  char config[SW_NAME_MAX + 1];  /* the cachesim config name: "p" + hex key */
} sw_point;

typedef struct sw_plan {
  sw_scene *scenes;  size_t nscenes;
  sw_trace *traces;  size_t ntraces;
  sw_point *points;  size_t npoints;
  size_t dropped;                /* points left out by constraints */
} sw_plan;

sw_status sw_plan_build(const sw_spec *s, sw_plan **out, sw_diag *diag);
void sw_plan_free(sw_plan *p);

/* ------------------------------------------------------------------------ */
/* 4. Results files (results.c)                                             */
/* ------------------------------------------------------------------------ */

/* The header line of a results file, without its newline: the trace
** factors, camera, the cache factors, point, trace_key, point_rows, then
** cachesim's columns (cs_csv_columns()). */
const char *sw_results_header(void);

/* Read a results file (a missing or empty one has no rows).  *done gets a
** malloc'd sorted array of the keys of its complete points.  Rows of
** incomplete points and a cut last line are an error unless repair is set;
** then they are dropped (counted in *dropped) and the file is rewritten
** atomically. */
sw_status sw_results_load(const char *path, int repair, uint64_t **done, size_t *ndone,
                          size_t *dropped, sw_diag *diag);
/* Whether key is in the sorted array done[0..ndone). */
int sw_results_has(const uint64_t *done, size_t ndone, uint64_t key);

/* Merge results files into out (atomically): each complete point once, in
** input order; a row found twice must be identical.  *rows gets the rows
** written. */
sw_status sw_results_merge(const char *const *inputs, size_t n, const char *out, size_t *rows,
                           sw_diag *diag);

#ifdef __cplusplus
}
#endif
#endif /* OCTRACE_SW_H */
