/*
** spec.c: the sweep specification, i.e. what a sweep file says (parts 1
** and 2 of sw.h; the format is specified in sweeps/sweep.md).
**
** A sweep file names a factorial design: trace factors (scene, depth,
** resolution, tiles, units, assignment, traversal, precision, camera) and
** cache factors (preset, lines, ways, policy, line_nodes, index), each a
** list of levels, plus per-depth overrides, the responses to record and
** constraints that leave points out.  This file reads such a file into an
** sw_spec and checks everything that can be checked without running a
** tool, so that a typo fails in a second instead of after an hour of
** tracing.  Expanding the spec into a plan is plan.c's job.
**
** The layout:
**
**   1. Status codes and factor names.
**   2. Messages and scalar readers: the "FILE:LINE: " prefix, the mapping
**      of txt_ errors to sw_status, small word and number checks.  Quoting
**      of user text, integers with k/M suffixes, names and depth ranges
**      are formats/text/txt.h's, shared with cachesim's config reader.
**   3. Level readers: one per factor, each turning the text of one level
**      into its normalized string ("4k" -> "4096") or an error.
**   4. The walk of the document: small helpers over libyaml's tree, then
**      factors, cameras, per-depth overrides, responses, constraints, the
**      trace and cache sections and the root.
**   5. Entry points: parse (txt_yaml_load: the event-stream check, then
**      libyaml's loader), load, free.
**
** Strictness.  As in cachesim's config reader (cachesim/config.c), which
** this file follows in approach and shares txt.h with, every input the
** reader does not understand is an error: an unknown or repeated key, a
** level given twice in one factor, an empty list, a value of the wrong
** kind or out of range.  Nothing is ever read as a default in silence.
** Each error is one line "FILE:LINE: problem" with the sw_status of its
** class (the table in sweep.md); LINE is 1-based and names the key or the
** value at fault.
**
** YAML documents may alias nodes, including into themselves, so the walk
** never recurses over the tree generically: it follows the fixed shape
** root -> section -> factor -> level -> camera key -> coordinate, at most
** six nodes deep, whatever the document holds.  Every check that compares
** items with each other (duplicate levels, cameras, responses) sorts them
** first, so that no input makes the reader quadratic.
*/
#include <assert.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <yaml.h>

#include "cs.h"
#include "fmt.h"
#include "sw.h"
#include "sw_internal.h"
#include "txt.h"

/* Deepest nesting of lists and mappings a sweep file may have.  Default
** 16: the format nests 5 deep (root, trace, camera list, camera, eye), so
** a deeper file is malformed anyway; refusing it early matters because
** libyaml's scanner takes time quadratic in the depth of nested flow
** collections.  Checked on the event stream before the document is
** loaded.  Beyond it: SW_E_SYNTAX. */
#define SW_SPEC_MAX_NESTING 16

/* Most anchors (&name) a sweep file may define.  Default 1024, far more
** than a hand-written file uses; libyaml's loader takes time quadratic in
** the number of anchors.  Beyond it: SW_E_VALUE. */
#define SW_SPEC_MAX_ANCHORS 1024

/* Largest sweep file read.  Default 4 MiB: a sweep file is written by
** hand and is a few hundred bytes to a few KB (a list of a thousand mesh
** paths is 100 KB); the bound keeps libyaml's tree (about 200 bytes a
** node) small whatever the input.  Beyond it: SW_E_VALUE. */
#define SW_SPEC_MAX_BYTES ((size_t)4 << 20)

/* Longest file name shown in a message prefix, in bytes.  Default 200
** (cut with "..."), the same as cachesim's. */
#define FILE_MAX 200

/* Longest scene level (a catalogue name or a mesh path), in bytes: the
** size of sw_scene.scene less its NUL.  Default 255. */
#define SCENE_MAX 255

/* Longest value in a per-depth override mapping, in bytes.  Default 64:
** every valid value (an integer, a policy name, a word) is shorter, so a
** longer one is refused before it is copied into the compact form. */
#define OVERRIDE_VALUE_MAX 64

/* ------------------------------------------------------------------------ */
/* 1. Status codes and factor names                                         */
/* ------------------------------------------------------------------------ */

const char *sw_strerror(sw_status s) {
  switch (s) {
  case SW_OK:        return "success";
  case SW_E_NOMEM:   return "out of memory";
  case SW_E_ARG:     return "invalid argument";
  case SW_E_IO:      return "I/O error";
  case SW_E_SYNTAX:  return "syntax error";
  case SW_E_KEY:     return "unknown, repeated or missing key";
  case SW_E_VALUE:   return "invalid value";
  case SW_E_EMPTY:   return "empty factor or design";
  case SW_E_TOOL:    return "a tool failed";
  case SW_E_RESULTS: return "malformed results file";
  }
  return "unknown error";
}

static const char *const trace_names[SW_T_NTRACE] = {
  "scene", "depth", "res", "tile", "units", "assign", "traversal", "precision"};
static const char *const cache_names[SW_C_NCACHE] = {
  "preset", "lines", "ways", "policy", "line_nodes", "index"};

const char *sw_trace_factor_name(int i) {
  return i >= 0 && i < SW_T_NTRACE ? trace_names[i] : NULL;
}
const char *sw_cache_factor_name(int i) {
  return i >= 0 && i < SW_C_NCACHE ? cache_names[i] : NULL;
}

/* The level of each factor that the file does not give (sw.h); NULL: the
** factor is required. */
static const char *const trace_defaults[SW_T_NTRACE] = {
  NULL, "8", "640x480", "2", "1", "block", "ordered", "double"};
static const char *const cache_defaults[SW_C_NCACHE] = {
  "thesis", "4096", "full", "lru", "1", "low"};

/* ------------------------------------------------------------------------ */
/* 2. Messages and scalar readers                                           */
/* ------------------------------------------------------------------------ */

/* Quoting of user text in messages (TXT_Q, at most TXT_QUOTE_MAX bytes)
** is txt.h's. */

/* The reader of one document. */
typedef struct rd {
  char file[FILE_MAX + 4];       /* cleaned file name for the prefix */
  sw_diag *diag;                 /* the caller's, may be NULL */
  yaml_document_t doc;           /* the loaded document */
} rd;

/* An error at `line` of the file: "FILE:LINE: message". */
static sw_status perr(rd *r, size_t line, sw_status st, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static sw_status perr(rd *r, size_t line, sw_status st, const char *fmt, ...) {
  char msg[sizeof r->diag->msg];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  return sw_fail(r->diag, st, "%s:%zu: %s", r->file, line, msg);
}

/* A txt_ error as an sw_status: NOMEM and SYNTAX keep their class, all
** else (a list or mapping where a single value belongs, a NUL byte, too
** many anchors) is SW_E_VALUE; the message gets the "FILE:LINE: " prefix,
** or "FILE: " for line 0.  TXT_OK is SW_OK. */
static sw_status from_txt(rd *r, txt_status ts, const txt_err *e) {
  if (ts == TXT_OK) return SW_OK;
  sw_status st = ts == TXT_E_NOMEM ? SW_E_NOMEM : ts == TXT_E_SYNTAX ? SW_E_SYNTAX : SW_E_VALUE;
  if (!e->line) return sw_fail(r->diag, st, "%s: %s", r->file, e->msg);
  return perr(r, e->line, st, "%s", e->msg);
}

/* Is s an integer in lo..hi (decimal digits, suffixes when `suffix`)? */
static int uint_in(const char *s, int suffix, uint64_t lo, uint64_t hi, uint64_t *v) {
  return txt_read_uint(s, suffix, v) == 1 && *v >= lo && *v <= hi;
}

/* A name (of the sweep, of a camera): 1..SW_NAME_MAX bytes of
** [A-Za-z0-9_.:+-]. */
static int name_ok(const char *s) { return txt_name_ok(s, SW_NAME_MAX); }
#define NAME_RULE "1..63 characters of A-Z a-z 0-9 _ . : + -"

/* Does s hold a control byte? */
static int has_control(const char *s) {
  for (; *s; s++)
    if ((unsigned char)*s < 0x20 || (unsigned char)*s == 0x7f) return 1;
  return 0;
}

/* Index of s in words[0..n), or -1. */
static int lookup(const char *s, const char *const *words, int n) {
  for (int i = 0; i < n; i++)
    if (!strcmp(s, words[i])) return i;
  return -1;
}

/* ------------------------------------------------------------------------ */
/* 3. Level readers                                                         */
/* ------------------------------------------------------------------------ */

/* A level reader checks the text s of one level of its factor, given on
** `line`, and writes its normalized form into out (LEVEL_CAP bytes).
** Normalized: integers in decimal without suffix or leading zeros, words
** as written (they are case-sensitive), policies by their registry name. */
#define LEVEL_CAP (SCENE_MAX + 1)
typedef sw_status (*level_reader)(rd *r, size_t line, const char *s, char *out);

static const char *const ASSIGN[] = {"block", "interleave", "octant"};
static const char *const TRAVERSAL[] = {"ordered", "thesis", "restart"};
static const char *const PRECISION[] = {"float", "double", "fixed", "exact"};
static const char *const PRESET[] = {"thesis", "naive", "uniform"};
static const char *const INDEX[] = {"low", "xor"};

/* A catalogue name or a mesh path, kept as written: 1..SCENE_MAX bytes,
** no control byte, no space at either end. */
static sw_status rd_scene(rd *r, size_t line, const char *s, char *out) {
  txt_qbuf q;
  size_t n = strlen(s);
  if (n == 0) return perr(r, line, SW_E_VALUE, "scene: empty name");
  if (n > SCENE_MAX)
    return perr(r, line, SW_E_VALUE, "scene '%s' is longer than %d bytes", TXT_Q(q, s), SCENE_MAX);
  if (has_control(s))
    return perr(r, line, SW_E_VALUE, "scene '%s' holds a control byte", TXT_Q(q, s));
  if (s[0] == ' ' || s[n - 1] == ' ')
    return perr(r, line, SW_E_VALUE, "scene '%s' starts or ends with a space", TXT_Q(q, s));
  memcpy(out, s, n + 1);
  return SW_OK;
}

/* An integer factor level in 1..hi, canonical decimal. */
static sw_status rd_count(rd *r, size_t line, const char *s, char *out, const char *what,
                          uint64_t hi) {
  txt_qbuf q;
  uint64_t v;
  if (!uint_in(s, 0, 1, hi, &v))
    return perr(r, line, SW_E_VALUE, "%s '%s' is not an integer in 1..%llu", what, TXT_Q(q, s),
                (unsigned long long)hi);
  snprintf(out, LEVEL_CAP, "%llu", (unsigned long long)v);
  return SW_OK;
}

static sw_status rd_depth(rd *r, size_t line, const char *s, char *out) {
  return rd_count(r, line, s, out, "depth", FMT_MORTON_MAX_DEPTH);
}

/* WxH, both sides 1..65535, lower-case x. */
static sw_status rd_res(rd *r, size_t line, const char *s, char *out) {
  txt_qbuf q;
  const char *x = strchr(s, 'x');
  uint64_t w = 0, h = 0;
  if (!x || txt_read_uint_n(s, (size_t)(x - s), 0, &w) != 1 || !uint_in(x + 1, 0, 1, 65535, &h) ||
      w < 1 || w > 65535)
    return perr(r, line, SW_E_VALUE, "res '%s' is not WxH with sides in 1..65535", TXT_Q(q, s));
  snprintf(out, LEVEL_CAP, "%llux%llu", (unsigned long long)w, (unsigned long long)h);
  return SW_OK;
}

/* Tile side: tracegen's --tile bound. */
static sw_status rd_tile(rd *r, size_t line, const char *s, char *out) {
  return rd_count(r, line, s, out, "tile", 65536);
}

static sw_status rd_units(rd *r, size_t line, const char *s, char *out) {
  return rd_count(r, line, s, out, "units", FMT_MAX_UNITS);
}

/* A word of `words`, copied. */
static sw_status rd_word(rd *r, size_t line, const char *s, char *out, const char *what,
                         const char *const *words, int n, const char *list) {
  txt_qbuf q;
  if (lookup(s, words, n) < 0)
    return perr(r, line, SW_E_VALUE, "%s '%s' is not %s", what, TXT_Q(q, s), list);
  snprintf(out, LEVEL_CAP, "%s", s);
  return SW_OK;
}

static sw_status rd_assign(rd *r, size_t line, const char *s, char *out) {
  return rd_word(r, line, s, out, "assign", ASSIGN, 3, "block, interleave or octant");
}

/* ordered, thesis, restart or shortstack:N with N in 1..64. */
static sw_status rd_traversal(rd *r, size_t line, const char *s, char *out) {
  txt_qbuf q;
  uint64_t v;
  if (!strncmp(s, "shortstack:", 11)) {
    if (!uint_in(s + 11, 0, 1, 64, &v))
      return perr(r, line, SW_E_VALUE, "traversal '%s': N of shortstack:N is not in 1..64",
                  TXT_Q(q, s));
    snprintf(out, LEVEL_CAP, "shortstack:%llu", (unsigned long long)v);
    return SW_OK;
  }
  return rd_word(r, line, s, out, "traversal", TRAVERSAL, 3,
                 "ordered, thesis, restart or shortstack:N");
}

static sw_status rd_precision(rd *r, size_t line, const char *s, char *out) {
  return rd_word(r, line, s, out, "precision", PRECISION, 4, "float, double, fixed or exact");
}

static sw_status rd_preset(rd *r, size_t line, const char *s, char *out) {
  txt_qbuf q;
  if (!strncmp(s, "thesis:", 7))
    return perr(r, line, SW_E_VALUE,
                "preset '%s' is not thesis, naive or uniform (give the size under lines)",
                TXT_Q(q, s));
  return rd_word(r, line, s, out, "preset", PRESET, 3, "thesis, naive or uniform");
}

/* Lines of a cache: 1..CS_MAX_LINES, suffixes k, M. */
static sw_status rd_lines(rd *r, size_t line, const char *s, char *out) {
  txt_qbuf q;
  uint64_t v;
  if (!uint_in(s, 1, 1, CS_MAX_LINES, &v))
    return perr(r, line, SW_E_VALUE, "lines '%s' is not an integer in 1..%llu (suffixes k, M)",
                TXT_Q(q, s), (unsigned long long)CS_MAX_LINES);
  snprintf(out, LEVEL_CAP, "%llu", (unsigned long long)v);
  return SW_OK;
}

/* `full`, or 1..CS_MAX_LINES with suffixes k, M. */
static sw_status rd_ways(rd *r, size_t line, const char *s, char *out) {
  txt_qbuf q;
  uint64_t v;
  if (!strcmp(s, "full")) {
    snprintf(out, LEVEL_CAP, "full");
    return SW_OK;
  }
  if (!uint_in(s, 1, 1, CS_MAX_LINES, &v))
    return perr(r, line, SW_E_VALUE, "ways '%s' is not 'full' or an integer in 1..%llu%s",
                TXT_Q(q, s), (unsigned long long)CS_MAX_LINES,
                txt_read_uint(s, 1, &v) == 1 && v == 0 ? " (write 'full' for one set)" : "");
  snprintf(out, LEVEL_CAP, "%llu", (unsigned long long)v);
  return SW_OK;
}

/* A policy of cachesim's registry, stored by its registry name. */
static sw_status rd_policy(rd *r, size_t line, const char *s, char *out) {
  txt_qbuf q;
  const cs_policy_ops *p = cs_policy_find(s);
  if (!p) {
    char known[200];
    cs_policy_names(known, sizeof known);
    return perr(r, line, SW_E_VALUE, "unknown policy '%s' (known: %s)", TXT_Q(q, s), known);
  }
  snprintf(out, LEVEL_CAP, "%s", cs_policy_name(p));
  return SW_OK;
}

static sw_status rd_line_nodes(rd *r, size_t line, const char *s, char *out) {
  txt_qbuf q;
  uint64_t v;
  if (txt_read_uint(s, 0, &v) != 1 || (v != 1 && v != 8))
    return perr(r, line, SW_E_VALUE, "line_nodes '%s' is not 1 or 8", TXT_Q(q, s));
  snprintf(out, LEVEL_CAP, "%llu", (unsigned long long)v);
  return SW_OK;
}

static sw_status rd_index(rd *r, size_t line, const char *s, char *out) {
  return rd_word(r, line, s, out, "index", INDEX, 2, "low or xor");
}

static const level_reader trace_readers[SW_T_NTRACE] = {
  rd_scene, rd_depth, rd_res, rd_tile, rd_units, rd_assign, rd_traversal, rd_precision};
static const level_reader cache_readers[SW_C_NCACHE] = {
  rd_preset, rd_lines, rd_ways, rd_policy, rd_line_nodes, rd_index};

/* ------------------------------------------------------------------------ */
/* 4. The walk of the document                                              */
/* ------------------------------------------------------------------------ */

/* Is n a YAML null: a plain scalar that is empty, ~ or null? */
static int is_null(const yaml_node_t *n) {
  if (n->type != YAML_SCALAR_NODE || n->data.scalar.style != YAML_PLAIN_SCALAR_STYLE) return 0;
  const char *s = (const char *)n->data.scalar.value;
  return !*s || !strcmp(s, "~") || !strcmp(s, "null") || !strcmp(s, "Null") ||
         !strcmp(s, "NULL");
}

/* The text of scalar n, or an error naming `what` (txt_scalar). */
static sw_status scalar(rd *r, const yaml_node_t *n, const char *what, const char **out) {
  txt_err e;
  return from_txt(r, txt_scalar(n, what, out, &e), &e);
}

/* The key and value of a pair; the key must be a scalar (txt_pair_key). */
static sw_status pair_key(rd *r, const yaml_node_pair_t *pr, const yaml_node_t **kn,
                          const yaml_node_t **vn, const char **key) {
  txt_err e;
  return from_txt(r, txt_pair_key(&r->doc, pr, kn, vn, key, &e), &e);
}

static yaml_node_t *item(rd *r, const yaml_node_t *seq, size_t i) {
  return yaml_document_get_node(&r->doc, seq->data.sequence.items.start[i]);
}
static size_t items(const yaml_node_t *seq) {
  return (size_t)(seq->data.sequence.items.top - seq->data.sequence.items.start);
}

/* Sort the keys of mapping n into slots: kn[i], vn[i] get the pair whose
** key is keys[i].  An unknown key or a key given twice is an error (`in`
** names the mapping in messages, `list` the known keys). */
static sw_status slot_keys(rd *r, const yaml_node_t *n, const char *in,
                           const char *const *keys, int nkeys, const char *list,
                           const yaml_node_t **kn, const yaml_node_t **vn) {
  txt_qbuf q;
  sw_status st;
  for (int i = 0; i < nkeys; i++) kn[i] = vn[i] = NULL;
  for (yaml_node_pair_t *pr = n->data.mapping.pairs.start; pr < n->data.mapping.pairs.top; pr++) {
    const yaml_node_t *k, *v;
    const char *key;
    if ((st = pair_key(r, pr, &k, &v, &key)) != SW_OK) return st;
    int i = lookup(key, keys, nkeys);
    if (i < 0)
      return perr(r, txt_node_line(k), SW_E_KEY, "%s%sunknown key '%s' (known: %s)", in,
                  *in ? ": " : "", TXT_Q(q, key), list);
    if (kn[i])
      return perr(r, txt_node_line(k), SW_E_KEY, "%s%skey '%s' given twice (first on line %zu)", in,
                  *in ? ": " : "", key, txt_node_line(kn[i]));
    kn[i] = k;
    vn[i] = v;
  }
  return SW_OK;
}

/* One string with where it came from, for the duplicate check. */
typedef struct sref {
  const char *s;                 /* the normalized string */
  size_t idx;                    /* its index in its list */
  size_t line;                   /* its line */
} sref;

static int sref_cmp(const void *a, const void *b) {
  const sref *x = a, *y = b;
  int c = strcmp(x->s, y->s);
  if (c) return c;
  return x->idx < y->idx ? -1 : x->idx > y->idx;
}

/* Find a string given twice among s[0..n).  Sorting by (string, index)
** puts each string's first use just before its first repeat; of all
** repeats, the one earliest in the list is reported: *dup gets its index
** and *first the index of the string's first use.  Returns 1 if found,
** 0 if none, -1 if out of memory. */
static int find_dup(char *const *s, const size_t *lines, size_t n, size_t *dup, size_t *first) {
  if (n < 2) return 0;
  sref *v = malloc(n * sizeof *v);
  if (!v) return -1;
  for (size_t i = 0; i < n; i++) v[i] = (sref){s[i], i, lines[i]};
  qsort(v, n, sizeof *v, sref_cmp);
  size_t best = n;
  for (size_t i = 1; i < n; i++)
    if (!strcmp(v[i].s, v[i - 1].s) && (best == n || v[i].idx < v[best].idx)) best = i;
  if (best < n) {
    *dup = v[best].idx;
    *first = v[best - 1].idx;
  }
  free(v);
  return best < n;
}

/* A list of strings being built, with the line of each. */
typedef struct slist {
  char **v;                      /* the strings, malloc'd */
  size_t *line;                  /* the line of each */
  size_t n, cap;
} slist;

static void slist_free(slist *l) {
  for (size_t i = 0; i < l->n; i++) free(l->v[i]);
  free(l->v);
  free(l->line);
  memset(l, 0, sizeof *l);
}

static sw_status slist_push(rd *r, slist *l, const char *s, size_t line) {
  if (l->n == l->cap) {
    size_t cap = l->cap ? l->cap * 2 : 8;
    char **v = realloc(l->v, cap * sizeof *v);
    if (v) l->v = v;
    size_t *ln = v ? realloc(l->line, cap * sizeof *ln) : NULL;
    if (!ln) return perr(r, line, SW_E_NOMEM, "out of memory");
    l->line = ln;
    l->cap = cap;
  }
  char *d = strdup(s);
  if (!d) return perr(r, line, SW_E_NOMEM, "out of memory");
  l->v[l->n] = d;
  l->line[l->n++] = line;
  return SW_OK;
}

/* Refuse a string given twice in l; `what` names the list and `noun` its
** items in the message. */
static sw_status slist_unique(rd *r, const slist *l, const char *what, const char *noun) {
  txt_qbuf q;
  size_t dup = 0, first = 0;
  int f = find_dup(l->v, l->line, l->n, &dup, &first);
  if (f < 0) return perr(r, 1, SW_E_NOMEM, "out of memory");
  if (f)
    return perr(r, l->line[dup], SW_E_VALUE, "%s: %s '%s' given twice (first on line %zu)", what,
                noun, TXT_Q(q, l->v[dup]), l->line[first]);
  return SW_OK;
}

/* Move l into a factor (l is left empty). */
static void slist_to_factor(slist *l, sw_factor *f) {
  f->v = l->v;
  f->n = l->n;
  free(l->line);
  memset(l, 0, sizeof *l);
}

/* A factor: a single level or a list of levels.  Steps:
**   1. a null value or an empty list has no level (SW_E_EMPTY); a
**      mapping is not a level list (SW_E_VALUE);
**   2. read each level with the factor's reader (items must be single,
**      non-null values);
**   3. refuse a level given twice (compared normalized: "4k" and "4096"
**      are the same level). */
static sw_status read_factor(rd *r, const char *what, const yaml_node_t *n,
                             level_reader reader, sw_factor *out) {
  sw_status st = SW_OK;
  slist l = {0};
  char norm[LEVEL_CAP];
  /* 1. */
  if (is_null(n))
    return perr(r, txt_node_line(n), SW_E_EMPTY, "%s: no level given (write a level or a list)",
                what);
  if (n->type == YAML_MAPPING_NODE)
    return perr(r, txt_node_line(n), SW_E_VALUE,
                "%s: expected a level or a list of levels, found a mapping", what);
  size_t count = n->type == YAML_SEQUENCE_NODE ? items(n) : 1;
  if (count == 0) return perr(r, txt_node_line(n), SW_E_EMPTY, "%s: empty list of levels", what);

  /* 2. */
  for (size_t i = 0; i < count; i++) {
    const yaml_node_t *it = n->type == YAML_SEQUENCE_NODE ? item(r, n, i) : n;
    const char *s;
    if (!it) { st = perr(r, txt_node_line(n), SW_E_SYNTAX, "broken list"); goto done; }
    if (it->type != YAML_SCALAR_NODE) {
      st = perr(r, txt_node_line(it), SW_E_VALUE, "%s: level %zu is a %s, not a single value", what,
                i + 1, txt_kind_name(it));
      goto done;
    }
    if (is_null(it)) {
      st = perr(r, txt_node_line(it), SW_E_VALUE, "%s: level %zu is empty", what, i + 1);
      goto done;
    }
    if ((st = scalar(r, it, what, &s)) != SW_OK) goto done;
    if ((st = reader(r, txt_node_line(it), s, norm)) != SW_OK) goto done;
    if ((st = slist_push(r, &l, norm, txt_node_line(it))) != SW_OK) goto done;
  }

  /* 3. */
  if ((st = slist_unique(r, &l, what, "level")) != SW_OK) goto done;
  slist_to_factor(&l, out);
done:
  slist_free(&l);
  return st;
}

/* A factor the file does not give: its default level. */
static sw_status default_factor(rd *r, const char *level, sw_factor *f) {
  f->v = malloc(sizeof *f->v);
  if (f->v) f->v[0] = strdup(level);
  if (!f->v || !f->v[0]) {
    free(f->v);
    f->v = NULL;
    return perr(r, 1, SW_E_NOMEM, "out of memory");
  }
  f->n = 1;
  return SW_OK;
}

/* ---- cameras ---- */

enum { CAM_NAME, CAM_EYE, CAM_TARGET, CAM_UP, CAM_FOV, CAM_ORTHO, CAM_COUNT };
static const char *const camera_keys[CAM_COUNT] = {"name", "eye", "target", "up", "fov", "ortho"};
#define CAMERA_KEY_LIST "name, eye, target, up, fov, ortho"

/* A finite number, written as decimal (strtod's syntax, but no hex and no
** inf or nan). */
static int read_double(const char *s, double *v) {
  char *end;
  if (!*s || strpbrk(s, "xXnNiI")) return 0;
  errno = 0;
  *v = strtod(s, &end);
  return *end == 0 && errno == 0 && isfinite(*v);
}

/* eye, target or up: a list of three numbers. */
static sw_status read_vec3(rd *r, const yaml_node_t *n, const char *what, double v[3]) {
  txt_qbuf q;
  sw_status st;
  if (n->type != YAML_SEQUENCE_NODE || items(n) != 3)
    return perr(r, txt_node_line(n), SW_E_VALUE,
                "camera %s: expected a list of 3 numbers [x, y, z]", what);
  for (size_t i = 0; i < 3; i++) {
    const yaml_node_t *it = item(r, n, i);
    const char *s;
    if (!it) return perr(r, txt_node_line(n), SW_E_SYNTAX, "broken list");
    if ((st = scalar(r, it, what, &s)) != SW_OK) return st;
    if (!read_double(s, &v[i]))
      return perr(r, txt_node_line(it), SW_E_VALUE, "camera %s: '%s' is not a finite number", what,
                  TXT_Q(q, s));
  }
  return SW_OK;
}

static double dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* One camera level: the word `default`, or a mapping.  Steps:
**   1. `default` (any other single value is an error);
**   2. the mapping's keys: name, eye, target and up are required, and
**      exactly one of fov and ortho;
**   3. the name: NAME_RULE, and not `default`;
**   4. the numbers: fov in (0, 180) degrees, ortho > 0;
**   5. the pose as tracegen checks it (tracegen/camera.c): eye and target
**      apart, up not parallel to the view direction. */
static sw_status read_camera(rd *r, const yaml_node_t *n, size_t idx, sw_camera *c) {
  const yaml_node_t *kn[CAM_COUNT], *vn[CAM_COUNT];
  const char *s;
  txt_qbuf q;
  sw_status st;
  memset(c, 0, sizeof *c);

  /* 1. */
  if (n->type == YAML_SCALAR_NODE) {
    if ((st = scalar(r, n, "camera", &s)) != SW_OK) return st;
    if (strcmp(s, "default"))
      return perr(r, txt_node_line(n), SW_E_VALUE,
                  "camera %zu: '%s' is not 'default' or a mapping {name, eye, target, up, fov}",
                  idx + 1, TXT_Q(q, s));
    c->is_default = 1;
    snprintf(c->name, sizeof c->name, "default");
    return SW_OK;
  }
  if (n->type != YAML_MAPPING_NODE)
    return perr(r, txt_node_line(n), SW_E_VALUE,
                "camera %zu: expected 'default' or a mapping, found a list", idx + 1);

  /* 2. */
  if ((st = slot_keys(r, n, "camera", camera_keys, CAM_COUNT, CAMERA_KEY_LIST, kn, vn)) != SW_OK)
    return st;
  for (int k = CAM_NAME; k <= CAM_UP; k++)
    if (!vn[k])
      return perr(r, txt_node_line(n), SW_E_KEY, "camera %zu: missing key '%s'", idx + 1,
                  camera_keys[k]);
  if (vn[CAM_FOV] && vn[CAM_ORTHO])
    return perr(r, txt_node_line(kn[CAM_ORTHO]), SW_E_KEY,
                "camera %zu: fov and ortho exclude each other (fov on line %zu)", idx + 1,
                txt_node_line(kn[CAM_FOV]));
  if (!vn[CAM_FOV] && !vn[CAM_ORTHO])
    return perr(r, txt_node_line(n), SW_E_KEY,
                "camera %zu: missing key 'fov' (perspective) or 'ortho' (orthographic)", idx + 1);

  /* 3. */
  if ((st = scalar(r, vn[CAM_NAME], "camera name", &s)) != SW_OK) return st;
  if (!name_ok(s))
    return perr(r, txt_node_line(vn[CAM_NAME]), SW_E_VALUE, "camera name '%s' is not " NAME_RULE,
                TXT_Q(q, s));
  if (!strcmp(s, "default"))
    return perr(r, txt_node_line(vn[CAM_NAME]), SW_E_VALUE,
                "camera name 'default' is tracegen's default framing (write the word default)");
  snprintf(c->name, sizeof c->name, "%s", s);

  /* 4. */
  if ((st = read_vec3(r, vn[CAM_EYE], "eye", c->eye)) != SW_OK) return st;
  if ((st = read_vec3(r, vn[CAM_TARGET], "target", c->target)) != SW_OK) return st;
  if ((st = read_vec3(r, vn[CAM_UP], "up", c->up)) != SW_OK) return st;
  c->ortho = vn[CAM_ORTHO] != NULL;
  const yaml_node_t *fv = c->ortho ? vn[CAM_ORTHO] : vn[CAM_FOV];
  const char *fk = c->ortho ? "ortho" : "fov";
  if ((st = scalar(r, fv, fk, &s)) != SW_OK) return st;
  if (!read_double(s, &c->fov) || (c->ortho ? !(c->fov > 0) : !(c->fov > 0 && c->fov < 180)))
    return perr(r, txt_node_line(fv), SW_E_VALUE, "camera '%s': %s '%s' %s", c->name, fk,
                TXT_Q(q, s), c->ortho ? "is not a view height > 0" : "is not in (0, 180) degrees");

  /* 5. */
  double f[3] = {c->target[0] - c->eye[0], c->target[1] - c->eye[1], c->target[2] - c->eye[2]};
  double x[3] = {f[1] * c->up[2] - f[2] * c->up[1], f[2] * c->up[0] - f[0] * c->up[2],
                 f[0] * c->up[1] - f[1] * c->up[0]};
  double nf = sqrt(dot3(f, f)), nu = sqrt(dot3(c->up, c->up)), nx = sqrt(dot3(x, x));
  if (!(nf > 0) || !isfinite(nf))
    return perr(r, txt_node_line(n), SW_E_VALUE, "camera '%s': eye and target coincide", c->name);
  if (!(nx > 1e-12 * nf * nu) || !isfinite(nx))
    return perr(r, txt_node_line(vn[CAM_UP]), SW_E_VALUE,
                "camera '%s': up is parallel to the view direction (or zero)", c->name);
  return SW_OK;
}

/* The camera factor: one camera or a list.  Steps:
**   1. absent: the default camera; null or [] has no level (SW_E_EMPTY);
**   2. read each camera;
**   3. refuse a name given twice. */
static sw_status read_cameras(rd *r, const yaml_node_t *n, sw_spec *s) {
  sw_status st;
  /* 1. */
  if (!n) {
    s->camera = calloc(1, sizeof *s->camera);
    if (!s->camera) return perr(r, 1, SW_E_NOMEM, "out of memory");
    s->camera->is_default = 1;
    snprintf(s->camera->name, sizeof s->camera->name, "default");
    s->ncamera = 1;
    return SW_OK;
  }
  if (is_null(n))
    return perr(r, txt_node_line(n), SW_E_EMPTY, "camera: no level given (write default, a camera "
                "or a list)");
  size_t count = n->type == YAML_SEQUENCE_NODE ? items(n) : 1;
  if (count == 0) return perr(r, txt_node_line(n), SW_E_EMPTY, "camera: empty list of levels");

  /* 2. */
  s->camera = calloc(count, sizeof *s->camera);
  char **names = calloc(count, sizeof *names);
  size_t *lines = calloc(count, sizeof *lines);
  if (!s->camera || !names || !lines) {
    st = perr(r, txt_node_line(n), SW_E_NOMEM, "out of memory");
    goto done;
  }
  for (size_t i = 0; i < count; i++) {
    const yaml_node_t *it = n->type == YAML_SEQUENCE_NODE ? item(r, n, i) : n;
    if (!it) { st = perr(r, txt_node_line(n), SW_E_SYNTAX, "broken list"); goto done; }
    if ((st = read_camera(r, it, i, &s->camera[i])) != SW_OK) goto done;
    s->ncamera = i + 1;
    names[i] = s->camera[i].name;
    lines[i] = txt_node_line(it);
  }

  /* 3. */
  size_t dup = 0, first = 0;
  int f = find_dup(names, lines, count, &dup, &first);
  if (f < 0) st = perr(r, 1, SW_E_NOMEM, "out of memory");
  else if (f)
    st = perr(r, lines[dup], SW_E_VALUE, "camera: level '%s' given twice (first on line %zu)",
              names[dup], lines[first]);
done:
  free(names);
  free(lines);
  return st;
}

/* ---- per-depth overrides ---- */

/* The keys of a cachesim level (cachesim/config.md, "Levels"), in the
** order the compact form is written, so that one cache is always written
** the same way whatever order the file gives its keys in. */
enum {
  OV_KIND, OV_LINES, OV_WAYS, OV_POLICY, OV_LINE_NODES, OV_INDEX, OV_TAG_BITS, OV_DATA_BITS,
  OV_SEED, OV_COUNT
};
static const char *const override_keys[OV_COUNT] = {
  "kind", "lines", "ways", "policy", "line_nodes", "index", "tag_bits", "data_bits", "seed"};
#define OVERRIDE_KEY_LIST "kind, lines, ways, policy, line_nodes, index, tag_bits, data_bits, seed"

/* cachesim's status as the sweep's. */
static sw_status from_cs(cs_status st) {
  switch (st) {
  case CS_OK: return SW_OK;
  case CS_E_NOMEM: return SW_E_NOMEM;
  case CS_E_KEY: return SW_E_KEY;
  case CS_E_ARG: return SW_E_ARG;
  default: return SW_E_VALUE;
  }
}

/* Apply the compact spec to a scratch config (cachesim's own check). */
static cs_status try_apply(const char *spec, cs_diag *d) {
  cs_config c;
  cs_config_init(&c, "scratch");
  return cs_level_apply(&c, spec, d);
}

/* Read a depth D or a range D-E (0..CS_MAX_LEVELS-1) into [*lo, *hi]. */
static sw_status read_range(rd *r, size_t line, const char *s, unsigned *lo, unsigned *hi) {
  txt_qbuf q;
  switch (txt_read_range(s, CS_MAX_LEVELS, lo, hi, NULL, NULL)) {
  case TXT_RANGE_OK:
    return SW_OK;
  case TXT_RANGE_FORM:
    return perr(r, line, SW_E_KEY, "levels: '%s' is not a depth D or a range D-E", TXT_Q(q, s));
  case TXT_RANGE_BIG:
    return perr(r, line, SW_E_VALUE, "levels: '%s': depths are 0..%d", TXT_Q(q, s),
                CS_MAX_LEVELS - 1);
  case TXT_RANGE_BACKWARD:
    break;
  }
  return perr(r, line, SW_E_VALUE, "levels: range '%s' is empty (write the low depth first)",
              TXT_Q(q, s));
}

/* Normalize one override value: lines and ways (suffixes) and the plain
** integers in decimal, policies by registry name; text that is not of its
** key's form is left as written for cachesim to refuse. */
static void override_norm(int k, const char *v, char *out, size_t cap) {
  uint64_t x;
  const cs_policy_ops *p;
  int suffix = k == OV_LINES || k == OV_WAYS;
  if ((k == OV_LINES || k == OV_WAYS || k == OV_LINE_NODES || k == OV_TAG_BITS ||
       k == OV_DATA_BITS || k == OV_SEED) &&
      txt_read_uint(v, suffix, &x) == 1)
    snprintf(out, cap, "%llu", (unsigned long long)x);
  else if (k == OV_POLICY && (p = cs_policy_find(v)) != NULL)
    snprintf(out, cap, "%s", cs_policy_name(p));
  else
    snprintf(out, cap, "%s", v);
}

/* One override entry "RANGE: VALUE" into its compact form.  Steps:
**   1. the range (normalized: "04-4" is "4");
**   2. a single value: the word bypass or infinite;
**   3. a mapping: known keys, none twice, single values free of the
**      compact form's separators (, and =); each pair is tried alone on a
**      scratch config, so that a bad value is reported on its own line;
**   4. the whole spec is tried, so that a bad geometry (or a key that
**      does not apply to the kind) is reported on the range's line. */
static sw_status read_override(rd *r, const yaml_node_t *kn, const char *key,
                               const yaml_node_t *vn, unsigned *lo, unsigned *hi, char **out) {
  char spec[OV_COUNT * (16 + OVERRIDE_VALUE_MAX) + 32], pair[256];
  char norm[OV_COUNT][OVERRIDE_VALUE_MAX + 1];
  const yaml_node_t *okn[OV_COUNT], *ovn[OV_COUNT];
  const char *v;
  cs_diag d;
  cs_status cst;
  sw_status st;
  txt_qbuf q;
  size_t n;

  /* 1. */
  if ((st = read_range(r, txt_node_line(kn), key, lo, hi)) != SW_OK) return st;
  if (*lo == *hi) n = (size_t)snprintf(spec, sizeof spec, "%u:", *lo);
  else n = (size_t)snprintf(spec, sizeof spec, "%u-%u:", *lo, *hi);

  /* 2. */
  if (vn->type == YAML_SCALAR_NODE) {
    if ((st = scalar(r, vn, "levels", &v)) != SW_OK) return st;
    if (strcmp(v, "bypass") && strcmp(v, "infinite"))
      return perr(r, txt_node_line(vn), SW_E_VALUE,
                  "levels %s: '%s' is not bypass, infinite or a mapping of level keys", key,
                  TXT_Q(q, v));
    snprintf(spec + n, sizeof spec - n, "%s", v);
  } else if (vn->type != YAML_MAPPING_NODE) {
    return perr(r, txt_node_line(vn), SW_E_VALUE,
                "levels %s: expected bypass, infinite or a mapping of level keys, found a list",
                TXT_Q(q, key));
  } else {
    /* 3. */
    char what[48];
    snprintf(what, sizeof what, "levels %.30s", key);
    if ((st = slot_keys(r, vn, what, override_keys, OV_COUNT, OVERRIDE_KEY_LIST, okn, ovn)) !=
        SW_OK)
      return st;
    int any = 0;
    for (int k = 0; k < OV_COUNT; k++) {
      if (!ovn[k]) continue;
      if ((st = scalar(r, ovn[k], override_keys[k], &v)) != SW_OK) return st;
      if (strlen(v) > OVERRIDE_VALUE_MAX || strpbrk(v, ",=") || has_control(v)) {
        txt_qbuf qv;
        return perr(r, txt_node_line(ovn[k]), SW_E_VALUE, "levels %s: %s '%s' is not a valid value",
                    TXT_Q(q, key), override_keys[k], TXT_Q(qv, v));
      }
      override_norm(k, v, norm[k], sizeof norm[k]);
      /* The precision bounds the value for the compiler too (norm[k] holds
      ** at most OVERRIDE_VALUE_MAX characters). */
      snprintf(pair, sizeof pair, "%u-%u:%s=%.*s", *lo, *hi, override_keys[k],
               OVERRIDE_VALUE_MAX, norm[k]);
      if ((cst = try_apply(pair, &d)) != CS_OK && cst != CS_E_GEOMETRY)
        return perr(r, txt_node_line(cst == CS_E_KEY ? okn[k] : ovn[k]), from_cs(cst),
                    "levels: %s", d.msg);
      n += (size_t)snprintf(spec + n, sizeof spec - n, "%s%s=%s", any ? "," : "",
                            override_keys[k], norm[k]);
      any = 1;
    }
    if (!any)
      return perr(r, txt_node_line(vn), SW_E_EMPTY, "levels %s: empty mapping (give level keys, "
                  "bypass or infinite)", TXT_Q(q, key));
  }

  /* 4. */
  if ((cst = try_apply(spec, &d)) != CS_OK)
    return perr(r, txt_node_line(kn), from_cs(cst), "levels: %s", d.msg);
  if (!(*out = strdup(spec))) return perr(r, txt_node_line(kn), SW_E_NOMEM, "out of memory");
  return SW_OK;
}

/* cache.levels: a mapping of depth ranges to overrides, no depth twice. */
static sw_status read_overrides(rd *r, const yaml_node_t *n, sw_spec *s) {
  size_t first[CS_MAX_LEVELS] = {0};   /* line where each depth was given */
  sw_status st;
  if (is_null(n))
    return perr(r, txt_node_line(n), SW_E_EMPTY, "levels: no override given");
  if (n->type != YAML_MAPPING_NODE)
    return perr(r, txt_node_line(n), SW_E_VALUE,
                "levels: expected a mapping from depths to caches, as in \"0-3\": infinite");
  size_t count = (size_t)(n->data.mapping.pairs.top - n->data.mapping.pairs.start);
  if (count == 0) return perr(r, txt_node_line(n), SW_E_EMPTY, "levels: empty mapping");
  if (count > CS_MAX_LEVELS) count = CS_MAX_LEVELS; /* more must overlap: refused below */
  s->override_spec = calloc(count, sizeof *s->override_spec);
  if (!s->override_spec) return perr(r, txt_node_line(n), SW_E_NOMEM, "out of memory");
  for (yaml_node_pair_t *pr = n->data.mapping.pairs.start; pr < n->data.mapping.pairs.top; pr++) {
    const yaml_node_t *k, *v;
    const char *key;
    unsigned lo, hi;
    char *spec = NULL;
    if ((st = pair_key(r, pr, &k, &v, &key)) != SW_OK) return st;
    if ((st = read_override(r, k, key, v, &lo, &hi, &spec)) != SW_OK) return st;
    for (unsigned dd = lo; dd <= hi; dd++)
      if (first[dd]) {
        free(spec);
        return perr(r, txt_node_line(k), SW_E_KEY,
                    "levels: depth %u given twice (first on line %zu)", dd, first[dd]);
      }
    for (unsigned dd = lo; dd <= hi; dd++) first[dd] = txt_node_line(k);
    assert(s->noverride < count);
    s->override_spec[s->noverride++] = spec;
  }
  return SW_OK;
}

/* ---- responses ---- */

/* The columns of cachesim's CSV a sweep may record (cachesim/cachesim.c). */
static const char *const RESPONSES[] = {
  "accesses", "hits", "misses", "compulsory", "capacity", "conflict", "hit_rate",
  "osm_reads", "naive_reads", "cache_bytes", "osm_bytes"};
#define NRESPONSES ((int)(sizeof RESPONSES / sizeof RESPONSES[0]))
#define RESPONSE_LIST "accesses, hits, misses, compulsory, capacity, conflict, hit_rate, " \
                      "osm_reads, naive_reads, cache_bytes, osm_bytes"

/* A list of single values (or one value) into l, each checked by `check`
** (NULL: taken as written); `what` names the key. */
static sw_status read_strings(rd *r, const yaml_node_t *n, const char *what, slist *l,
                              sw_status (*check)(rd *, size_t, const char *, char *,
                                                 size_t)) {
  sw_status st;
  char buf[256];
  if (is_null(n)) return perr(r, txt_node_line(n), SW_E_EMPTY, "%s: nothing given", what);
  if (n->type == YAML_MAPPING_NODE)
    return perr(r, txt_node_line(n), SW_E_VALUE, "%s: expected a list, found a mapping", what);
  size_t count = n->type == YAML_SEQUENCE_NODE ? items(n) : 1;
  if (count == 0) return perr(r, txt_node_line(n), SW_E_EMPTY, "%s: empty list", what);
  for (size_t i = 0; i < count; i++) {
    const yaml_node_t *it = n->type == YAML_SEQUENCE_NODE ? item(r, n, i) : n;
    const char *s;
    if (!it) return perr(r, txt_node_line(n), SW_E_SYNTAX, "broken list");
    if (it->type == YAML_SCALAR_NODE && is_null(it))
      return perr(r, txt_node_line(it), SW_E_VALUE, "%s: item %zu is empty", what, i + 1);
    if ((st = scalar(r, it, what, &s)) != SW_OK) return st;
    if ((st = check(r, txt_node_line(it), s, buf, sizeof buf)) != SW_OK) return st;
    if ((st = slist_push(r, l, buf, txt_node_line(it))) != SW_OK) return st;
  }
  return SW_OK;
}

static sw_status check_response(rd *r, size_t line, const char *s, char *out, size_t cap) {
  txt_qbuf q;
  if (lookup(s, RESPONSES, NRESPONSES) < 0)
    return perr(r, line, SW_E_VALUE, "unknown response '%s' (known: " RESPONSE_LIST ")",
                TXT_Q(q, s));
  snprintf(out, cap, "%s", s);
  return SW_OK;
}

/* ---- constraints ---- */

/* Factors whose levels are numbers, which <, <=, > and >= compare (ways
** `full` compares as the point's lines, sweep.md). */
static int numeric_factor(const char *name) {
  static const char *const num[] = {"depth", "tile", "units", "lines", "ways", "line_nodes"};
  return lookup(name, num, 6) >= 0;
}

static int factor_known(const char *name) {
  return lookup(name, trace_names, SW_T_NTRACE) >= 0 ||
         lookup(name, cache_names, SW_C_NCACHE) >= 0;
}
#define FACTOR_LIST "scene, depth, res, tile, units, assign, traversal, precision, preset, " \
                    "lines, ways, policy, line_nodes, index"

/* One operand at *p: a factor name [A-Za-z_][A-Za-z0-9_]* or an integer
** (suffixes k, M).  Writes its normalized text into out (SW_NAME_MAX + 1
** bytes) and *is_int; advances *p. */
static sw_status constraint_operand(rd *r, size_t line, const char *text, const char **p,
                                    char *out, int *is_int) {
  txt_qbuf q;
  const char *s = *p, *e = s;
  uint64_t v;
  if ((*s >= 'a' && *s <= 'z') || (*s >= 'A' && *s <= 'Z') || *s == '_') {
    while ((*e >= 'a' && *e <= 'z') || (*e >= 'A' && *e <= 'Z') || (*e >= '0' && *e <= '9') ||
           *e == '_')
      e++;
    char name[SW_NAME_MAX + 1];
    size_t n = (size_t)(e - s);
    if (n > SW_NAME_MAX) n = SW_NAME_MAX;
    memcpy(name, s, n);
    name[n] = 0;
    if ((size_t)(e - s) > SW_NAME_MAX || !factor_known(name))
      return perr(r, line, SW_E_VALUE, "constraint '%s': unknown factor '%s' (known: "
                  FACTOR_LIST ")", TXT_Q(q, text), name);
    snprintf(out, SW_NAME_MAX + 1, "%s", name);
    *is_int = 0;
  } else if (*s >= '0' && *s <= '9') {
    while ((*e >= '0' && *e <= '9') || *e == 'k' || *e == 'K' || *e == 'M') e++;
    int rr = txt_read_uint_n(s, (size_t)(e - s), 1, &v);
    if (rr != 1)
      return perr(r, line, SW_E_VALUE,
                  "constraint '%s': '%.*s' is not an integer in "
                  "0..2^64-1 (suffixes k, M)",
                  TXT_Q(q, text), (int)((e - s) > TXT_QUOTE_MAX ? TXT_QUOTE_MAX : (e - s)), s);
    snprintf(out, SW_NAME_MAX + 1, "%llu", (unsigned long long)v);
    *is_int = 1;
  } else {
    return perr(r, line, SW_E_VALUE, "constraint '%s' is not 'A OP B' (A and B factors or "
                "integers, OP one of < <= > >= == !=)", TXT_Q(q, text));
  }
  *p = e;
  return SW_OK;
}

/* A constraint "A OP B".  Steps:
**   1. the text fits sw_constraint.text and holds no control byte but
**      tabs;
**   2. A, OP and B, with optional blanks between and around them;
**   3. the types: at least one side a factor; <, <=, >, >= only between
**      numbers (numeric factors and integers); == and != between two
**      numbers or two non-numeric factors. */
static sw_status read_constraint(rd *r, size_t line, const char *text, sw_constraint *c) {
  static const char *const OPS[] = {"<=", ">=", "==", "!=", "<", ">"};
  txt_qbuf q;
  sw_status st;
  int li, ri;
  memset(c, 0, sizeof *c);
  /* 1. */
  int ctl = 0;
  for (const char *t = text; *t; t++) ctl |= *t != '\t' && ((unsigned char)*t < 0x20 || *t == 0x7f);
  if (strlen(text) >= sizeof c->text || ctl)
    return perr(r, line, SW_E_VALUE, "constraint '%s' is longer than %zu bytes or holds a "
                "control byte", TXT_Q(q, text), sizeof c->text - 1);
  snprintf(c->text, sizeof c->text, "%s", text);

  /* 2. */
  const char *p = text;
  while (*p == ' ' || *p == '\t') p++;
  if ((st = constraint_operand(r, line, text, &p, c->lhs, &li)) != SW_OK) return st;
  while (*p == ' ' || *p == '\t') p++;
  int op = -1;
  for (int i = 0; i < 6 && op < 0; i++)
    if (!strncmp(p, OPS[i], strlen(OPS[i]))) op = i;
  size_t oplen = op >= 0 ? strlen(OPS[op]) : 0;
  /* "=", "=<", "<>", "===" and the like: a bad operator */
  size_t k = strspn(p, "<>=!~");
  if (k == 0)
    return perr(r, line, SW_E_VALUE, "constraint '%s': no operator after '%s' (use < <= > >= "
                "== !=)", TXT_Q(q, text), c->lhs);
  if (op < 0 || k != oplen)
    return perr(r, line, SW_E_VALUE, "constraint '%s': bad operator '%.*s' (use < <= > >= == "
                "!=)", TXT_Q(q, text), (int)(k > 8 ? 8 : k), p);
  snprintf(c->op, sizeof c->op, "%s", OPS[op]);
  p += oplen;
  while (*p == ' ' || *p == '\t') p++;
  if ((st = constraint_operand(r, line, text, &p, c->rhs, &ri)) != SW_OK) return st;
  while (*p == ' ' || *p == '\t') p++;
  if (*p)
    return perr(r, line, SW_E_VALUE, "constraint '%s': unexpected '%.10s' after the second "
                "operand", TXT_Q(q, text), p);

  /* 3. */
  if (li && ri)
    return perr(r, line, SW_E_VALUE, "constraint '%s' names no factor", TXT_Q(q, text));
  int ln = li || numeric_factor(c->lhs), rn = ri || numeric_factor(c->rhs);
  if (op != 2 && op != 3 && (!ln || !rn))
    return perr(r, line, SW_E_VALUE, "constraint '%s': %s orders numbers only, and '%s' is not "
                "a numeric factor (depth, tile, units, lines, ways, line_nodes)", TXT_Q(q, text),
                c->op, ln ? c->rhs : c->lhs);
  if (ln != rn)
    return perr(r, line, SW_E_VALUE, "constraint '%s' compares the numeric %s with the "
                "non-numeric '%s'", TXT_Q(q, text), ln ? c->lhs : c->rhs, ln ? c->rhs : c->lhs);
  return SW_OK;
}

/* The constraints: a list of strings (or one); the same constraint twice
** (normalized "A OP B") is refused. */
static sw_status read_constraints(rd *r, const yaml_node_t *n, sw_spec *s) {
  sw_status st = SW_OK;
  slist norm = {0};
  txt_qbuf q;
  if (is_null(n)) return perr(r, txt_node_line(n), SW_E_EMPTY, "constraints: nothing given");
  if (n->type == YAML_MAPPING_NODE)
    return perr(r, txt_node_line(n), SW_E_VALUE,
                "constraints: expected a list of \"A OP B\", found "
                "a mapping");
  size_t count = n->type == YAML_SEQUENCE_NODE ? items(n) : 1;
  if (count == 0) return perr(r, txt_node_line(n), SW_E_EMPTY, "constraints: empty list");
  s->constraints = calloc(count, sizeof *s->constraints);
  if (!s->constraints) return perr(r, txt_node_line(n), SW_E_NOMEM, "out of memory");
  for (size_t i = 0; i < count; i++) {
    const yaml_node_t *it = n->type == YAML_SEQUENCE_NODE ? item(r, n, i) : n;
    const char *text;
    char buf[3 * SW_NAME_MAX + 8];
    if (!it) { st = perr(r, txt_node_line(n), SW_E_SYNTAX, "broken list"); goto done; }
    if ((st = scalar(r, it, "constraints", &text)) != SW_OK) goto done;
    sw_constraint *c = &s->constraints[i];
    if ((st = read_constraint(r, txt_node_line(it), text, c)) != SW_OK) goto done;
    s->nconstraints = i + 1;
    snprintf(buf, sizeof buf, "%s %s %s", c->lhs, c->op, c->rhs);
    if ((st = slist_push(r, &norm, buf, txt_node_line(it))) != SW_OK) goto done;
  }
  size_t dup = 0, first = 0;
  int f = find_dup(norm.v, norm.line, norm.n, &dup, &first);
  if (f < 0) st = perr(r, 1, SW_E_NOMEM, "out of memory");
  else if (f)
    st = perr(r, norm.line[dup], SW_E_VALUE, "constraint '%s' given twice (first on line %zu)",
              TXT_Q(q, s->constraints[dup].text), norm.line[first]);
done:
  slist_free(&norm);
  return st;
}

/* ---- sections and root ---- */

/* A YAML 1.1 boolean, from its text. */
static int read_bool(const char *s, int *v) {
  static const char *const yes[] = {"true", "True", "TRUE", "yes", "Yes", "YES", "on", "On", "ON"};
  static const char *const no[] = {"false", "False", "FALSE", "no", "No", "NO", "off", "Off",
                                   "OFF"};
  if (lookup(s, yes, 9) >= 0) { *v = 1; return 1; }
  if (lookup(s, no, 9) >= 0) { *v = 0; return 1; }
  return 0;
}

/* The trace section's keys: the trace factors, then camera and solid. */
enum { TR_CAMERA = SW_T_NTRACE, TR_SOLID, TR_COUNT };
static const char *const trace_keys[TR_COUNT] = {
  "scene", "depth", "res", "tile", "units", "assign", "traversal", "precision", "camera", "solid"};
#define TRACE_KEY_LIST "scene, depth, res, tile, units, assign, traversal, precision, camera, " \
                       "solid"

/* trace: a mapping.  Steps:
**   1. the keys (scene required);
**   2. every factor, given or default;
**   3. the cameras;
**   4. solid, a single boolean. */
static sw_status read_trace(rd *r, const yaml_node_t *kt, const yaml_node_t *n,
                            sw_spec *s) {
  const yaml_node_t *kn[TR_COUNT], *vn[TR_COUNT];
  const char *v;
  txt_qbuf q;
  sw_status st;
  /* 1. */
  if (is_null(n) || n->type != YAML_MAPPING_NODE)
    return perr(r, txt_node_line(n), SW_E_VALUE, "trace: expected a mapping of trace factors "
                "(scene: ..., depth: ...), found %s", is_null(n) ? "nothing" : txt_kind_name(n));
  if ((st = slot_keys(r, n, "trace", trace_keys, TR_COUNT, TRACE_KEY_LIST, kn, vn)) != SW_OK)
    return st;
  if (!vn[SW_T_SCENE])
    return perr(r, txt_node_line(kt), SW_E_KEY, "trace: missing key 'scene' (it has no default)");
  /* 2. */
  for (int f = 0; f < SW_T_NTRACE; f++) {
    if (vn[f]) st = read_factor(r, trace_names[f], vn[f], trace_readers[f], &s->trace[f]);
    else st = default_factor(r, trace_defaults[f], &s->trace[f]);
    if (st != SW_OK) return st;
  }
  /* 3. */
  if ((st = read_cameras(r, vn[TR_CAMERA], s)) != SW_OK) return st;
  /* 4. */
  if (vn[TR_SOLID]) {
    if (vn[TR_SOLID]->type != YAML_SCALAR_NODE)
      return perr(r, txt_node_line(vn[TR_SOLID]), SW_E_VALUE,
                  "solid: expected true or false, found a %s (solid is not a factor)",
                  txt_kind_name(vn[TR_SOLID]));
    if ((st = scalar(r, vn[TR_SOLID], "solid", &v)) != SW_OK) return st;
    if (!read_bool(v, &s->solid))
      return perr(r, txt_node_line(vn[TR_SOLID]), SW_E_VALUE, "solid: '%s' is not true or false",
                  TXT_Q(q, v));
  }
  return SW_OK;
}

/* The cache section's keys: the cache factors, then levels. */
enum { CA_LEVELS = SW_C_NCACHE, CA_COUNT };
static const char *const cache_keys[CA_COUNT] = {
  "preset", "lines", "ways", "policy", "line_nodes", "index", "levels"};
#define CACHE_KEY_LIST "preset, lines, ways, policy, line_nodes, index, levels"

/* cache: a mapping, or absent (every factor at its default). */
static sw_status read_cache(rd *r, const yaml_node_t *n, sw_spec *s) {
  const yaml_node_t *kn[CA_COUNT] = {0}, *vn[CA_COUNT] = {0};
  sw_status st;
  if (n) {
    if (is_null(n) || n->type != YAML_MAPPING_NODE)
      return perr(r, txt_node_line(n), SW_E_VALUE, "cache: expected a mapping of cache factors "
                  "(preset: ..., lines: ...), found %s", is_null(n) ? "nothing" : txt_kind_name(n));
    if ((st = slot_keys(r, n, "cache", cache_keys, CA_COUNT, CACHE_KEY_LIST, kn, vn)) != SW_OK)
      return st;
  }
  for (int f = 0; f < SW_C_NCACHE; f++) {
    if (vn[f]) st = read_factor(r, cache_names[f], vn[f], cache_readers[f], &s->cache[f]);
    else st = default_factor(r, cache_defaults[f], &s->cache[f]);
    if (st != SW_OK) return st;
  }
  if (vn[CA_LEVELS]) return read_overrides(r, vn[CA_LEVELS], s);
  return SW_OK;
}

enum { RT_NAME, RT_TRACE, RT_CACHE, RT_RESPONSES, RT_CONSTRAINTS, RT_COUNT };
static const char *const root_keys[RT_COUNT] = {
  "name", "trace", "cache", "responses", "constraints"};
#define ROOT_KEY_LIST "name, trace, cache, responses, constraints"

/* The document.  Steps:
**   1. the root is a mapping of known keys, none twice;
**   2. name (required, NAME_RULE);
**   3. trace (required), then cache;
**   4. responses: known columns, none twice;
**   5. constraints. */
static sw_status read_document(rd *r, sw_spec *s) {
  const yaml_node_t *kn[RT_COUNT], *vn[RT_COUNT];
  yaml_node_t *root = yaml_document_get_root_node(&r->doc);
  const char *v;
  txt_qbuf q;
  sw_status st;
  /* 1. */
  if (!root)
    return perr(r, 1, SW_E_SYNTAX, "empty document (expected a mapping with name and trace)");
  if (root->type != YAML_MAPPING_NODE)
    return perr(r, txt_node_line(root), SW_E_VALUE, "expected a mapping with name and trace, found "
                "a %s", txt_kind_name(root));
  if ((st = slot_keys(r, root, "", root_keys, RT_COUNT, ROOT_KEY_LIST, kn, vn)) != SW_OK)
    return st;
  /* 2. */
  if (!vn[RT_NAME]) return perr(r, txt_node_line(root), SW_E_KEY, "missing key 'name'");
  if ((st = scalar(r, vn[RT_NAME], "name", &v)) != SW_OK) return st;
  if (!name_ok(v))
    return perr(r, txt_node_line(vn[RT_NAME]), SW_E_VALUE, "name '%s' is not " NAME_RULE,
                TXT_Q(q, v));
  snprintf(s->name, sizeof s->name, "%s", v);
  /* 3. */
  if (!vn[RT_TRACE])
    return perr(r, txt_node_line(root), SW_E_KEY, "missing key 'trace' (at least trace: {scene: "
                "...})");
  if ((st = read_trace(r, kn[RT_TRACE], vn[RT_TRACE], s)) != SW_OK) return st;
  if ((st = read_cache(r, vn[RT_CACHE], s)) != SW_OK) return st;
  /* 4. */
  if (vn[RT_RESPONSES]) {
    slist l = {0};
    st = read_strings(r, vn[RT_RESPONSES], "responses", &l, check_response);
    if (st == SW_OK) st = slist_unique(r, &l, "responses", "response");
    if (st == SW_OK) {
      s->responses = l.v;
      s->nresponses = l.n;
      free(l.line);
    } else {
      slist_free(&l);
    }
    if (st != SW_OK) return st;
  }
  /* 5. */
  if (vn[RT_CONSTRAINTS]) return read_constraints(r, vn[RT_CONSTRAINTS], s);
  return SW_OK;
}

/* ------------------------------------------------------------------------ */
/* 5. Entry points                                                          */
/* ------------------------------------------------------------------------ */

/* The invariants of a spec that sw_spec_parse hands out (run under
** assert): every factor has levels, every level a string, one camera at
** least, counts and arrays agree. */
#ifndef NDEBUG
static int spec_ok(const sw_spec *s) {
  if (!name_ok(s->name) || !s->camera || s->ncamera < 1) return 0;
  for (int f = 0; f < SW_T_NTRACE; f++) {
    if (!s->trace[f].v || s->trace[f].n < 1) return 0;
    for (size_t i = 0; i < s->trace[f].n; i++)
      if (!s->trace[f].v[i]) return 0;
  }
  for (int f = 0; f < SW_C_NCACHE; f++) {
    if (!s->cache[f].v || s->cache[f].n < 1) return 0;
    for (size_t i = 0; i < s->cache[f].n; i++)
      if (!s->cache[f].v[i]) return 0;
  }
  if ((s->noverride && !s->override_spec) || (s->nresponses && !s->responses) ||
      (s->nconstraints && !s->constraints))
    return 0;
  for (size_t i = 0; i < s->ncamera; i++)
    if (!s->camera[i].name[0] || (s->camera[i].is_default && strcmp(s->camera[i].name, "default")))
      return 0;
  return 1;
}
#endif

/* What a sweep file may hold of YAML (txt_yaml_load). */
static const txt_yaml_rules sweep_rules = {
  .max_nesting = SW_SPEC_MAX_NESTING,
  .max_anchors = SW_SPEC_MAX_ANCHORS,
  .nest_note = "a sweep file nests 5",
  .second_note = "a sweep file holds one",
};

/* Parse text.  Steps:
**   1. check the arguments and the size; set up the message prefix;
**   2. check nesting and anchors on the event stream, and
**   3. load the first YAML document, and refuse a second one (both by
**      txt_yaml_load);
**   4. read the document into a new spec; on failure free it. */
sw_status sw_spec_parse(const char *text, size_t len, const char *name, sw_spec **out,
                        sw_diag *diag) {
  rd r;
  txt_err e;
  sw_status st;
  sw_spec *s = NULL;

  /* 1. */
  if (out) *out = NULL;
  if (!out || (!text && len)) return sw_fail(diag, SW_E_ARG, "no text or output given");
  if (!text) text = "";
  if (!name) name = "<sweep>";
  memset(&r, 0, sizeof r);
  r.diag = diag;
  txt_clean(r.file, name, FILE_MAX);
  if (strlen(name) >= sizeof s->path)
    return sw_fail(diag, SW_E_ARG, "%s: file name longer than %zu bytes", r.file,
                sizeof s->path - 1);
  if (len > SW_SPEC_MAX_BYTES)
    return sw_fail(diag, SW_E_VALUE, "%s: larger than the %zu MiB a sweep file may be", r.file,
                SW_SPEC_MAX_BYTES >> 20);

  /* 2, 3. */
  if ((st = from_txt(&r, txt_yaml_load(text, len, &sweep_rules, &r.doc, &e), &e)) != SW_OK)
    return st;

  /* 4. */
  s = calloc(1, sizeof *s);
  if (!s) {
    st = sw_fail(diag, SW_E_NOMEM, "%s: out of memory", r.file);
    goto done;
  }
  snprintf(s->path, sizeof s->path, "%s", name);
  st = read_document(&r, s);
  if (st == SW_OK) {
    assert(spec_ok(s));
    *out = s;
  } else {
    sw_spec_free(s);
  }
done:
  yaml_document_delete(&r.doc);
  return st;
}

sw_status sw_spec_load(const char *path, sw_spec **out, sw_diag *diag) {
  char eb[128], pb[FILE_MAX + 4];
  if (out) *out = NULL;
  if (!path || !out) return sw_fail(diag, SW_E_ARG, "no path or output given");
  txt_clean(pb, path, FILE_MAX);
  char *buf;
  size_t len;
  fmt_error fe;
  memset(&fe, 0, sizeof fe);
  switch (fmt_read_file(path, SW_SPEC_MAX_BYTES, &buf, &len, &fe)) {
  case FMT_OK: break;
  case FMT_E_NOMEM: return sw_fail(diag, SW_E_NOMEM, "%s: out of memory", pb);
  case FMT_E_LIMIT:
    return sw_fail(diag, SW_E_VALUE, "%s: larger than the %zu MiB a sweep file may be", pb,
                   (size_t)SW_SPEC_MAX_BYTES >> 20);
  default:
    return sw_fail(diag, SW_E_IO, "%s: cannot %s: %s", pb, fe.what,
                   strerror_r(fe.sys_errno, eb, sizeof eb));
  }
  sw_status st = sw_spec_parse(buf, len, path, out, diag);
  free(buf);
  return st;
}

static void factor_free(sw_factor *f) {
  if (f->v)
    for (size_t i = 0; i < f->n; i++) free(f->v[i]);
  free(f->v);
}

void sw_spec_free(sw_spec *s) {
  if (!s) return;
  for (int f = 0; f < SW_T_NTRACE; f++) factor_free(&s->trace[f]);
  for (int f = 0; f < SW_C_NCACHE; f++) factor_free(&s->cache[f]);
  free(s->camera);
  for (size_t i = 0; i < s->noverride; i++) free(s->override_spec[i]);
  free(s->override_spec);
  for (size_t i = 0; i < s->nresponses; i++) free(s->responses[i]);
  free(s->responses);
  free(s->constraints);
  free(s);
}
