/*
** plan.c: a sweep spec expanded into its job graph (sw_plan_build).
**
** The plan has three layers, each deduplicated by content key:
**
**   scenes  one per (scene, depth): voxelize runs once for each;
**   traces  one per trace key (scene key and the other trace factors):
**           tracegen runs once for each;
**   points  one per (trace, cache point): cachesim simulates all the points
**           of a trace in one batch, over one decode pass.
**
** A content key is the XXH64 of a canonical text that names everything the
** artifact depends on, the octrace version included (sweeps/sweep.md,
** "Keys"), so an artifact made by an earlier sweep, or another sweep file,
** is found and reused, and one made by another version is not:
**
**   scene  "octrace VERSION scene|<scene>|<file bytes hash or catalogue>|
**           depth=D|solid=S"
**   trace  "octrace VERSION trace|<scene key>|res=..|tile=..|units=..|
**           assign=..|traversal=..|precision=..|camera=<pose>"
**   point  "octrace VERSION point|<trace key>|preset=..|lines=..|ways=..|
**           policy=..|line_nodes=..|index=..|levels=<overrides>"
**
** The `naive` preset ignores the other cache factors, so its points are
** deduplicated to one per trace (its other factors are written "-").
** Constraints drop points before keys are made.
**
** sw_point_config() turns a point into the cachesim config it stands for;
** the plan checks every point that way, so an impossible geometry is a plan
** error naming the point, not a failure halfway through a run.
*/
#include "sw.h"
#include "sw_internal.h"

#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <xxhash.h>

#include "cs.h"

/* Hash of a whole file, or 0 when it cannot be read (the scene is then
** taken as a catalogue name). */
static uint64_t file_hash(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return 0;
  XXH64_state_t *st = XXH64_createState();
  if (!st) { fclose(f); return 0; }
  XXH64_reset(st, 0);
  char buf[1 << 16];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, f)) > 0) XXH64_update(st, buf, n);
  uint64_t h = ferror(f) ? 0 : XXH64_digest(st);
  XXH64_freeState(st);
  fclose(f);
  return h ? h : 1;
}

static uint64_t key_of(const char *text) { return XXH64(text, strlen(text), 0); }

/* The canonical text of a camera pose. */
static void camera_text(const sw_camera *c, char *buf, size_t n) {
  if (c->is_default) { snprintf(buf, n, "default"); return; }
  snprintf(buf, n, "%s:%s:%.17g,%.17g,%.17g:%.17g,%.17g,%.17g:%.17g,%.17g,%.17g:%.17g",
           c->name, c->ortho ? "ortho" : "persp", c->eye[0], c->eye[1], c->eye[2],
           c->target[0], c->target[1], c->target[2], c->up[0], c->up[1], c->up[2], c->fov);
}

/* Numeric value of a factor level for constraints: integers, `full` (the
** point's lines), WxH (pixels); returns 0 if not a number. */
static int level_number(const char *name, const char *v, const char *lines, double *out) {
  if (!strcmp(v, "full")) return level_number("lines", lines, lines, out);
  char *end;
  errno = 0;
  double x = strtod(v, &end);
  if (end != v && *end == 'x') {
    double y = strtod(end + 1, &end);
    if (*end) return 0;
    *out = x * y;
    return 1;
  }
  (void)name;
  if (end == v || *end || errno) return 0;
  *out = x;
  return 1;
}

/* The value of factor `name` at a point (trace levels t, cache levels c),
** or a literal integer; NULL if the name is unknown. */
static const char *factor_value(const char *name, const char *const *t, const char *const *c) {
  for (int i = 0; i < SW_T_NTRACE; i++)
    if (!strcmp(name, sw_trace_factor_name(i))) return t[i];
  for (int i = 0; i < SW_C_NCACHE; i++)
    if (!strcmp(name, sw_cache_factor_name(i))) return c[i];
  return NULL;
}

/* 1 if the point satisfies constraint k, 0 if not, -1 if it cannot be
** evaluated (message in diag). */
static int constraint_holds(const sw_constraint *k, const char *const *t, const char *const *c,
                            sw_diag *diag) {
  const char *a = factor_value(k->lhs, t, c), *b = factor_value(k->rhs, t, c);
  if (!a) a = k->lhs;
  if (!b) b = k->rhs;
  const char *lines = c[SW_C_LINES];
  double x, y;
  int cmp;
  if (level_number(k->lhs, a, lines, &x) && level_number(k->rhs, b, lines, &y)) {
    cmp = x < y ? -1 : x > y;
  } else if (!strcmp(k->op, "==") || !strcmp(k->op, "!=")) {
    cmp = strcmp(a, b) ? 1 : 0;
  } else {
    sw_fail(diag, SW_E_VALUE, "constraint '%s': '%s' and '%s' are not both numbers", k->text, a,
            b);
    return -1;
  }
  if (!strcmp(k->op, "<")) return cmp < 0;
  if (!strcmp(k->op, "<=")) return cmp <= 0;
  if (!strcmp(k->op, ">")) return cmp > 0;
  if (!strcmp(k->op, ">=")) return cmp >= 0;
  if (!strcmp(k->op, "==")) return cmp == 0;
  return cmp != 0;
}

static void *grow(void *p, size_t *cap, size_t need, size_t elem) {
  if (need <= *cap) return p;
  size_t c = *cap ? *cap * 2 : 64;
  while (c < need) c *= 2;
  void *q = realloc(p, c * elem);
  if (q) *cap = c;
  return q;
}

/* The lines of the thesis preset at depth d for deep-level lines L. */
static uint64_t thesis_lines(unsigned d, uint64_t L) {
  static const uint64_t top[4] = {1, 8, 64, 512};
  return d < 4 ? top[d] : L;
}

/* Build the cachesim config of point p (cache levels v[], overrides of the
** spec), named name:
**   1. the preset: naive is every depth bypassed; thesis and uniform give
**      each cached depth its lines (thesis: 1, 8, 64, 512, then L);
**   2. every cached depth gets ways (capped at its lines: full), policy,
**      line_nodes and index;
**   3. the spec's per-level overrides, in order (cachesim's --level form). */
sw_status sw_point_config(const sw_spec *s, const char *const *v, const char *name,
                          cs_config *out, sw_diag *diag) {
  cs_config_init(out, name);
  const char *preset = v[SW_C_PRESET];
  if (!strcmp(preset, "naive")) {                                      /* 1 */
    out->deflt.kind = CS_KIND_BYPASS;
  } else {
    char *end;
    uint64_t L = strtoull(v[SW_C_LINES], &end, 10);
    if (!L || *end) return sw_fail(diag, SW_E_VALUE, "lines '%s' is not a positive integer",
                                   v[SW_C_LINES]);
    uint64_t W = 0;
    if (strcmp(v[SW_C_WAYS], "full")) {
      W = strtoull(v[SW_C_WAYS], &end, 10);
      if (!W || *end) return sw_fail(diag, SW_E_VALUE, "ways '%s' is not a positive integer",
                                     v[SW_C_WAYS]);
    }
    const cs_policy_ops *pol = cs_policy_find(v[SW_C_POLICY]);
    if (!pol) return sw_fail(diag, SW_E_VALUE, "unknown policy '%s'", v[SW_C_POLICY]);
    uint32_t ln = (uint32_t)strtoul(v[SW_C_LINE_NODES], NULL, 10);
    for (unsigned d = 0; d <= CS_MAX_LEVELS; d++) {                    /* 2 */
      cs_level_cfg *l = d < CS_MAX_LEVELS ? &out->level[d] : &out->deflt;
      int thesis = !strcmp(preset, "thesis");
      if (d < CS_MAX_LEVELS && (!thesis || d >= 4)) continue;  /* the default covers them */
      cs_level_default(l);
      l->lines = thesis && d < 4 ? thesis_lines(d, L) : L;
      l->ways = W && W < l->lines ? W : 0;
      l->policy = pol;
      l->line_nodes = ln == 8 ? 8 : 1;
      l->data_bits = 16 * l->line_nodes;
      l->index = strcmp(v[SW_C_INDEX], "xor") ? CS_INDEX_LOW : CS_INDEX_XOR;
    }
  }
  for (size_t i = 0; i < s->noverride; i++) {                         /* 3 */
    cs_diag cd;
    if (cs_level_apply(out, s->override_spec[i], &cd))
      return sw_fail(diag, SW_E_VALUE, "override '%s': %s", s->override_spec[i], cd.msg);
  }
  return SW_OK;
}

/* The expansion:
**   1. scenes: every (scene, depth), keyed;
**   2. traces: every combination of the other trace factors and cameras
**      per scene, keyed;
**   3. points: every combination of cache factors per trace, filtered by
**      the constraints, naive deduplicated, each config checked. */
sw_status sw_plan_build(const sw_spec *s, sw_plan **out, sw_diag *diag) {
  *out = NULL;
  sw_plan *p = calloc(1, sizeof *p);
  if (!p) return sw_fail(diag, SW_E_NOMEM, "out of memory");
  size_t cap_s = 0, cap_t = 0, cap_p = 0;
  char text[4096], cam[512];
  sw_status st = SW_OK;
  const sw_factor *tf = s->trace, *cf = s->cache;
  /* 1. */
  for (size_t a = 0; a < tf[SW_T_SCENE].n && !st; a++) {
    uint64_t fh = file_hash(tf[SW_T_SCENE].v[a]);   /* once per mesh, not per depth */
    for (size_t b = 0; b < tf[SW_T_DEPTH].n && !st; b++) {
      if (!(p->scenes = grow(p->scenes, &cap_s, p->nscenes + 1, sizeof *p->scenes))) {
        st = sw_fail(diag, SW_E_NOMEM, "out of memory");
        break;
      }
      sw_scene *sc = &p->scenes[p->nscenes++];
      memset(sc, 0, sizeof *sc);
      snprintf(sc->scene, sizeof sc->scene, "%s", tf[SW_T_SCENE].v[a]);
      sc->depth = (unsigned)strtoul(tf[SW_T_DEPTH].v[b], NULL, 10);
      snprintf(text, sizeof text, "octrace %s scene|%s|%s%016" PRIx64 "|depth=%u|solid=%d",
               OCTRACE_VERSION, sc->scene, fh ? "file:" : "catalogue:", fh, sc->depth, s->solid);
      sc->key = key_of(text);
    }
  }
  /* 2. The odometer walks res, tile, units, assign, traversal, precision,
  ** camera for each scene. */
  for (size_t si = 0; si < p->nscenes && !st; si++) {
    size_t idx[SW_T_NTRACE + 1] = {0};
    const int dims[] = {SW_T_RES, SW_T_TILE, SW_T_UNITS, SW_T_ASSIGN, SW_T_TRAVERSAL,
                        SW_T_PRECISION};
    const size_t nd = sizeof dims / sizeof dims[0];
    for (;;) {
      for (size_t ci = 0; ci < s->ncamera && !st; ci++) {
        if (!(p->traces = grow(p->traces, &cap_t, p->ntraces + 1, sizeof *p->traces))) {
          st = sw_fail(diag, SW_E_NOMEM, "out of memory");
          break;
        }
        sw_trace *t = &p->traces[p->ntraces++];
        memset(t, 0, sizeof *t);
        t->scene = si;
        t->level[SW_T_SCENE] = tf[SW_T_SCENE].v[si / tf[SW_T_DEPTH].n];
        t->level[SW_T_DEPTH] = tf[SW_T_DEPTH].v[si % tf[SW_T_DEPTH].n];
        for (size_t k = 0; k < nd; k++) t->level[dims[k]] = tf[dims[k]].v[idx[k]];
        t->camera = &s->camera[ci];
        unsigned w = 0, h = 0;
        sscanf(t->level[SW_T_RES], "%ux%u", &w, &h);
        t->est_rays = (uint64_t)w * h;
        camera_text(t->camera, cam, sizeof cam);
        snprintf(text, sizeof text, "octrace %s trace|%016" PRIx64 "|res=%s|tile=%s|units=%s|"
                 "assign=%s|traversal=%s|precision=%s|camera=%s", OCTRACE_VERSION,
                 p->scenes[si].key, t->level[SW_T_RES], t->level[SW_T_TILE],
                 t->level[SW_T_UNITS], t->level[SW_T_ASSIGN], t->level[SW_T_TRAVERSAL],
                 t->level[SW_T_PRECISION], cam);
        t->key = key_of(text);
      }
      size_t k = 0;
      while (k < nd && ++idx[k] == tf[dims[k]].n) idx[k++] = 0;
      if (k == nd || st) break;
    }
  }
  /* 3. */
  char ov[2048];
  size_t ol = 0;
  ov[0] = 0;
  for (size_t i = 0; i < s->noverride; i++)
    ol += (size_t)snprintf(ov + ol, ol < sizeof ov ? sizeof ov - ol : 0, "%s%s", i ? ";" : "",
                           s->override_spec[i]);
  for (size_t ti = 0; ti < p->ntraces && !st; ti++) {
    size_t idx[SW_C_NCACHE] = {0};
    int naive_done = 0;
    for (;;) {
      const char *v[SW_C_NCACHE];
      for (int k = 0; k < SW_C_NCACHE; k++) v[k] = cf[k].v[idx[k]];
      int keep = 1;
      int naive = !strcmp(v[SW_C_PRESET], "naive");
      if (naive) {
        static const char *const dash = "-";
        if (naive_done) keep = 0;
        for (int k = 1; k < SW_C_NCACHE; k++) v[k] = dash;
      }
      for (size_t k = 0; k < s->nconstraints && keep && !naive; k++) {
        int h = constraint_holds(&s->constraints[k], p->traces[ti].level, v, diag);
        if (h < 0) { st = SW_E_VALUE; break; }
        if (!h) { keep = 0; p->dropped++; }
      }
      if (keep && !st) {
        if (naive) naive_done = 1;
        if (!(p->points = grow(p->points, &cap_p, p->npoints + 1, sizeof *p->points))) {
          st = sw_fail(diag, SW_E_NOMEM, "out of memory");
          break;
        }
        sw_point *pt = &p->points[p->npoints++];
        memset(pt, 0, sizeof *pt);
        pt->trace = ti;
        memcpy(pt->level, v, sizeof v);
        snprintf(text, sizeof text, "octrace %s point|%016" PRIx64 "|preset=%s|lines=%s|ways=%s|"
                 "policy=%s|line_nodes=%s|index=%s|levels=%s", OCTRACE_VERSION,
                 p->traces[ti].key, v[SW_C_PRESET], v[SW_C_LINES], v[SW_C_WAYS],
                 v[SW_C_POLICY], v[SW_C_LINE_NODES], v[SW_C_INDEX], ov);
        pt->key = key_of(text);
        snprintf(pt->config, sizeof pt->config, "p%016" PRIx64, pt->key);
        cs_config cc;
        sw_diag pd;
        cs_diag cd;
        unsigned depth = (unsigned)strtoul(p->traces[ti].level[SW_T_DEPTH], NULL, 10);
        if (sw_point_config(s, pt->level, pt->config, &cc, &pd))
          st = sw_fail(diag, pd.status, "%s: point %s/%s/%s/%s: %s", s->path, v[SW_C_PRESET],
                       v[SW_C_LINES], v[SW_C_WAYS], v[SW_C_POLICY], pd.msg);
        else if (cs_config_check(&cc, depth, &cd))
          st = sw_fail(diag, SW_E_VALUE, "%s: point preset=%s lines=%s ways=%s policy=%s "
                       "line_nodes=%s index=%s at depth %u: %s (add a constraint to leave it "
                       "out)", s->path, v[SW_C_PRESET], v[SW_C_LINES], v[SW_C_WAYS],
                       v[SW_C_POLICY], v[SW_C_LINE_NODES], v[SW_C_INDEX], depth, cd.msg);
      }
      int k = 0;
      while (k < SW_C_NCACHE && ++idx[k] == cf[k].n) idx[k++] = 0;
      if (k == SW_C_NCACHE || st) break;
    }
  }
  if (!st && !p->npoints) st = sw_fail(diag, SW_E_EMPTY, "%s: the constraints leave no point",
                                       s->path);
  if (st) { sw_plan_free(p); return st; }
  *out = p;
  return SW_OK;
}

void sw_plan_free(sw_plan *p) {
  if (!p) return;
  free(p->scenes);
  free(p->traces);
  free(p->points);
  free(p);
}
