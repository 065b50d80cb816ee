/*
** test_spec.c: tests of the sweep specification (sw.h parts 1 and 2,
** sweeps/spec.c; the format is sweeps/sweep.md).
**
** The parts:
**   1. Names: sw_strerror and the factor names.
**   2. Defaults: a file giving only name and scene gets every default
**      that sw.h lists (written out here, not taken from spec.c).
**   3. Normalization: levels compare and are stored in one spelling.
**   4. A full spec (block and JSON), cameras, overrides (checked again by
**      applying them with cs_level_apply), responses, constraints.
**   5. Errors: one case per error class, with its status and its line.
**   6. Random specs: an independent writer here puts random valid levels
**      in random spellings, key orders and styles; they must read back as
**      the normalized levels the writer expects; a level repeated in
**      another spelling must fail on its line.
**   7. Golden files under tests/golden/sweep: every good/NAME.yaml|json
**      must read and dump (dump() below) exactly as good/NAME.dump; every
**      bad/NAME.yaml|json must fail as bad/NAME.err says: one line
**      "STATUS LINE: PHRASE", the status's enum name, then the text the
**      message must hold right after "PATH:".
**   8. Files: load errors, and sw_spec_free(NULL).
*/
#include <dirent.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cs.h"
#include "sw.h"
#include "t.h"

#define GOLDEN OCTRACE_TESTDATA "/golden/sweep"

/* ---- helpers ---- */

static const char *status_names[] = {
  "SW_OK", "SW_E_NOMEM", "SW_E_ARG", "SW_E_IO", "SW_E_SYNTAX", "SW_E_KEY", "SW_E_VALUE",
  "SW_E_EMPTY", "SW_E_TOOL", "SW_E_RESULTS"};
#define NSTATUS ((int)(sizeof status_names / sizeof status_names[0]))

static int status_of(const char *name) {
  for (int i = 0; i < NSTATUS; i++)
    if (!strcmp(status_names[i], name)) return i;
  return -1;
}

static int one_line(const sw_diag *d) { return d->msg[0] && !strchr(d->msg, '\n'); }

static sw_spec *parse(const char *text, sw_diag *d) {
  sw_spec *s = NULL;
  memset(d, 0, sizeof *d);
  sw_status st = sw_spec_parse(text, strlen(text), "t.yaml", &s, d);
  if (st != SW_OK) {
    fprintf(stderr, "  unexpected failure: %s\n--- text:\n%s\n---\n", d->msg, text);
    return NULL;
  }
  return s;
}

/* Does factor f hold exactly the levels of the NULL-terminated list? */
static int levels_are(const sw_factor *f, const char *const *want) {
  size_t n = 0;
  while (want[n]) n++;
  int ok = f->n == n;
  for (size_t i = 0; ok && i < n; i++) ok = !strcmp(f->v[i], want[i]);
  if (!ok) {
    fprintf(stderr, "  levels:");
    for (size_t i = 0; i < f->n; i++) fprintf(stderr, " '%s'", f->v[i]);
    fprintf(stderr, "  want:");
    for (size_t i = 0; i < n; i++) fprintf(stderr, " '%s'", want[i]);
    fputc('\n', stderr);
  }
  return ok;
}
#define LV(...) ((const char *const[]){__VA_ARGS__, NULL})

/* ---- 1. names ---- */

static void test_names(void) {
  const char *trace[] = {"scene", "depth", "res", "tile", "units", "assign", "traversal",
                         "precision"};
  const char *cache[] = {"preset", "lines", "ways", "policy", "line_nodes", "index"};
  T_EQ_INT(SW_T_NTRACE, 8);
  T_EQ_INT(SW_C_NCACHE, 6);
  for (int i = 0; i < SW_T_NTRACE; i++) T_CHECK(!strcmp(sw_trace_factor_name(i), trace[i]));
  for (int i = 0; i < SW_C_NCACHE; i++) T_CHECK(!strcmp(sw_cache_factor_name(i), cache[i]));
  T_CHECK(sw_trace_factor_name(-1) == NULL && sw_trace_factor_name(SW_T_NTRACE) == NULL);
  T_CHECK(sw_cache_factor_name(-1) == NULL && sw_cache_factor_name(SW_C_NCACHE) == NULL);
  for (int i = 0; i < NSTATUS; i++) {
    const char *a = sw_strerror((sw_status)i);
    T_CHECK(a && *a && strcmp(a, "unknown error"));
    for (int j = 0; j < i; j++) T_CHECK(strcmp(a, sw_strerror((sw_status)j)));
  }
  T_CHECK(!strcmp(sw_strerror((sw_status)99), "unknown error"));
}

/* ---- 2. defaults ---- */

static void test_defaults(void) {
  sw_diag d;
  sw_spec *s = parse("name: a\ntrace:\n  scene: teapot\n", &d);
  if (!T_CHECK(s != NULL)) return;
  T_CHECK(!strcmp(s->name, "a"));
  T_CHECK(!strcmp(s->path, "t.yaml"));
  T_CHECK(levels_are(&s->trace[SW_T_SCENE], LV("teapot")));
  T_CHECK(levels_are(&s->trace[SW_T_DEPTH], LV("8")));
  T_CHECK(levels_are(&s->trace[SW_T_RES], LV("640x480")));
  T_CHECK(levels_are(&s->trace[SW_T_TILE], LV("2")));
  T_CHECK(levels_are(&s->trace[SW_T_UNITS], LV("1")));
  T_CHECK(levels_are(&s->trace[SW_T_ASSIGN], LV("block")));
  T_CHECK(levels_are(&s->trace[SW_T_TRAVERSAL], LV("ordered")));
  T_CHECK(levels_are(&s->trace[SW_T_PRECISION], LV("double")));
  T_CHECK(levels_are(&s->cache[SW_C_PRESET], LV("thesis")));
  T_CHECK(levels_are(&s->cache[SW_C_LINES], LV("4096")));
  T_CHECK(levels_are(&s->cache[SW_C_WAYS], LV("full")));
  T_CHECK(levels_are(&s->cache[SW_C_POLICY], LV("lru")));
  T_CHECK(levels_are(&s->cache[SW_C_LINE_NODES], LV("1")));
  T_CHECK(levels_are(&s->cache[SW_C_INDEX], LV("low")));
  T_EQ_U64(s->ncamera, 1);
  T_CHECK(s->camera[0].is_default && !strcmp(s->camera[0].name, "default"));
  T_EQ_U64(s->noverride, 0);
  T_EQ_U64(s->nresponses, 0);
  T_EQ_U64(s->nconstraints, 0);
  T_EQ_INT(s->solid, 0);
  sw_spec_free(s);

  /* An empty cache mapping is every default too; a scalar is one level. */
  s = parse("{name: b, trace: {scene: 'my mesh.off', solid: yes}, cache: {}}", &d);
  if (!T_CHECK(s != NULL)) return;
  T_CHECK(levels_are(&s->trace[SW_T_SCENE], LV("my mesh.off")));
  T_CHECK(levels_are(&s->cache[SW_C_LINES], LV("4096")));
  T_EQ_INT(s->solid, 1);
  sw_spec_free(s);
}

/* ---- 3. normalization ---- */

static void test_normalize(void) {
  sw_diag d;
  sw_spec *s = parse("name: n\n"
                     "trace:\n"
                     "  scene: [teapot, ./teapot, /tmp/x.off]\n"
                     "  depth: ['05', \"6\", 021]\n"
                     "  res: [0640x0480, 1x65535]\n"
                     "  tile: [02, 65536]\n"
                     "  units: [001, 65535]\n"
                     "  traversal: [ordered, shortstack:08, 'shortstack:64', thesis, restart]\n"
                     "  precision: [float, double, fixed, exact]\n"
                     "  assign: [block, interleave, octant]\n"
                     "  solid: False\n"
                     "cache:\n"
                     "  preset: [thesis, naive, uniform]\n"
                     "  lines: [1, 4k, 1M, 4194304K, 0512]\n"
                     "  ways: [full, 2K, 08]\n"
                     "  policy: [LRU, Srrip, opt]\n"
                     "  line_nodes: [8, 01]\n"
                     "  index: [xor, low]\n",
                     &d);
  if (!T_CHECK(s != NULL)) return;
  T_CHECK(levels_are(&s->trace[SW_T_SCENE], LV("teapot", "./teapot", "/tmp/x.off")));
  T_CHECK(levels_are(&s->trace[SW_T_DEPTH], LV("5", "6", "21")));
  T_CHECK(levels_are(&s->trace[SW_T_RES], LV("640x480", "1x65535")));
  T_CHECK(levels_are(&s->trace[SW_T_TILE], LV("2", "65536")));
  T_CHECK(levels_are(&s->trace[SW_T_UNITS], LV("1", "65535")));
  T_CHECK(levels_are(&s->trace[SW_T_TRAVERSAL],
                     LV("ordered", "shortstack:8", "shortstack:64", "thesis", "restart")));
  T_CHECK(levels_are(&s->trace[SW_T_PRECISION], LV("float", "double", "fixed", "exact")));
  T_CHECK(levels_are(&s->trace[SW_T_ASSIGN], LV("block", "interleave", "octant")));
  T_CHECK(levels_are(&s->cache[SW_C_PRESET], LV("thesis", "naive", "uniform")));
  T_CHECK(levels_are(&s->cache[SW_C_LINES], LV("1", "4096", "1048576", "4294967296", "512")));
  T_CHECK(levels_are(&s->cache[SW_C_WAYS], LV("full", "2048", "8")));
  T_CHECK(levels_are(&s->cache[SW_C_POLICY], LV("lru", "srrip", "opt")));
  T_CHECK(levels_are(&s->cache[SW_C_LINE_NODES], LV("8", "1")));
  T_CHECK(levels_are(&s->cache[SW_C_INDEX], LV("xor", "low")));
  T_EQ_INT(s->solid, 0);
  sw_spec_free(s);
}

/* ---- 4. a full spec ---- */

static const char *FULL_YAML =
    "name: thesis\n"                                                   /* 1 */
    "trace:\n"                                                         /* 2 */
    "  scene: [teapot, bunny, dragon, armadillo]\n"                    /* 3 */
    "  depth: [5, 6, 7, 8, 9, 10]\n"                                   /* 4 */
    "  res: [640x480, 1920x1080]\n"                                    /* 5 */
    "  tile: [2, 10, 20, 40]\n"                                        /* 6 */
    "  units: [1]\n"                                                   /* 7 */
    "  assign: [block]\n"                                              /* 8 */
    "  traversal: [ordered]\n"                                         /* 9 */
    "  precision: [double]\n"                                          /* 10 */
    "  camera:\n"                                                      /* 11 */
    "    - default\n"                                                  /* 12 */
    "    - {name: front, eye: [0, 0, 3], target: [0, 0, 0], up: [0, 1, 0], fov: 40}\n"
    "    - {name: top, ortho: 2.5, eye: [0, 3, 0], target: [0, 0, 0], up: [0, 0, -1]}\n"
    "  solid: true\n"                                                  /* 15 */
    "cache:\n"                                                         /* 16 */
    "  preset: [thesis, uniform]\n"                                    /* 17 */
    "  lines: [512, 4096, 32k, 256k]\n"                                /* 18 */
    "  ways: [full, 8]\n"                                              /* 19 */
    "  policy: [lru, srrip]\n"                                         /* 20 */
    "  line_nodes: [1, 8]\n"                                           /* 21 */
    "  index: [low]\n"                                                 /* 22 */
    "  levels:\n"                                                      /* 23 */
    "    \"0-3\": infinite\n"                                          /* 24 */
    "    4-9: {policy: SRRIP, ways: 8, lines: 4k}\n"                   /* 25 */
    "    10: bypass\n"                                                 /* 26 */
    "    11: {kind: infinite, line_nodes: 8}\n"                        /* 27 */
    "responses: [hit_rate, osm_reads]\n"                               /* 28 */
    "constraints: [\"lines >= ways\", 'depth<=9', \"line_nodes != 8\", \"64k > lines\"]\n";

static const char *FULL_JSON =
    "{\"name\": \"thesis\",\n"
    " \"trace\": {\"scene\": [\"teapot\", \"bunny\", \"dragon\", \"armadillo\"],\n"
    "           \"depth\": [5, 6, 7, 8, 9, 10], \"res\": [\"640x480\", \"1920x1080\"],\n"
    "           \"tile\": [2, 10, 20, 40], \"units\": [1], \"assign\": [\"block\"],\n"
    "           \"traversal\": [\"ordered\"], \"precision\": [\"double\"],\n"
    "           \"camera\": [\"default\",\n"
    "             {\"name\": \"front\", \"eye\": [0, 0, 3], \"target\": [0, 0, 0], \"up\": [0, 1, 0], \"fov\": 40},\n"
    "             {\"name\": \"top\", \"ortho\": 2.5, \"eye\": [0, 3, 0], \"target\": [0, 0, 0], \"up\": [0, 0, -1]}],\n"
    "           \"solid\": true},\n"
    " \"cache\": {\"preset\": [\"thesis\", \"uniform\"], \"lines\": [512, 4096, \"32k\", \"256k\"],\n"
    "           \"ways\": [\"full\", 8], \"policy\": [\"lru\", \"srrip\"], \"line_nodes\": [1, 8],\n"
    "           \"index\": [\"low\"],\n"
    "           \"levels\": {\"0-3\": \"infinite\", \"4-9\": {\"policy\": \"SRRIP\", \"ways\": 8, \"lines\": \"4k\"},\n"
    "                      \"10\": \"bypass\", \"11\": {\"kind\": \"infinite\", \"line_nodes\": 8}}},\n"
    " \"responses\": [\"hit_rate\", \"osm_reads\"],\n"
    " \"constraints\": [\"lines >= ways\", \"depth<=9\", \"line_nodes != 8\", \"64k > lines\"]}\n";

static void check_full(const sw_spec *s) {
  T_CHECK(!strcmp(s->name, "thesis"));
  T_CHECK(levels_are(&s->trace[SW_T_SCENE], LV("teapot", "bunny", "dragon", "armadillo")));
  T_CHECK(levels_are(&s->trace[SW_T_DEPTH], LV("5", "6", "7", "8", "9", "10")));
  T_CHECK(levels_are(&s->trace[SW_T_RES], LV("640x480", "1920x1080")));
  T_CHECK(levels_are(&s->trace[SW_T_TILE], LV("2", "10", "20", "40")));
  T_CHECK(levels_are(&s->cache[SW_C_PRESET], LV("thesis", "uniform")));
  T_CHECK(levels_are(&s->cache[SW_C_LINES], LV("512", "4096", "32768", "262144")));
  T_CHECK(levels_are(&s->cache[SW_C_WAYS], LV("full", "8")));
  T_CHECK(levels_are(&s->cache[SW_C_POLICY], LV("lru", "srrip")));
  T_CHECK(levels_are(&s->cache[SW_C_LINE_NODES], LV("1", "8")));
  T_EQ_INT(s->solid, 1);

  /* cameras */
  if (T_EQ_U64(s->ncamera, 3)) {
    const sw_camera *c = s->camera;
    T_CHECK(c[0].is_default && !strcmp(c[0].name, "default"));
    T_CHECK(!c[1].is_default && !c[1].ortho && !strcmp(c[1].name, "front"));
    T_CHECK(c[1].eye[0] == 0 && c[1].eye[1] == 0 && c[1].eye[2] == 3);
    T_CHECK(c[1].target[0] == 0 && c[1].target[1] == 0 && c[1].target[2] == 0);
    T_CHECK(c[1].up[0] == 0 && c[1].up[1] == 1 && c[1].up[2] == 0);
    T_CHECK(c[1].fov == 40);
    T_CHECK(!c[2].is_default && c[2].ortho && !strcmp(c[2].name, "top") && c[2].fov == 2.5);
    T_CHECK(c[2].eye[1] == 3 && c[2].up[2] == -1);
  }

  /* overrides: canonical key order, normalized values */
  const char *ov[] = {"0-3:infinite", "4-9:lines=4096,ways=8,policy=srrip", "10:bypass",
                      "11:kind=infinite,line_nodes=8"};
  if (T_EQ_U64(s->noverride, 4))
    for (int i = 0; i < 4; i++)
      if (!T_CHECK(!strcmp(s->override_spec[i], ov[i])))
        fprintf(stderr, "  override %d: '%s'\n", i, s->override_spec[i]);
  /* ... which cachesim reads as the caches the file means */
  cs_config c;
  cs_diag cd;
  T_EQ_INT(cs_preset("thesis:512", &c, &cd), CS_OK);
  for (size_t i = 0; i < s->noverride; i++) T_EQ_INT(cs_level_apply(&c, s->override_spec[i], &cd), CS_OK);
  T_EQ_INT(c.level[0].kind, CS_KIND_INFINITE);
  T_EQ_INT(c.level[3].kind, CS_KIND_INFINITE);
  T_EQ_INT(c.level[4].kind, CS_KIND_CACHE);
  T_EQ_U64(c.level[9].lines, 4096);
  T_EQ_U64(c.level[9].ways, 8);
  T_CHECK(c.level[9].policy == cs_policy_find("srrip"));
  T_EQ_INT(c.level[10].kind, CS_KIND_BYPASS);
  T_EQ_INT(c.level[11].kind, CS_KIND_INFINITE);
  T_EQ_U64(c.level[11].line_nodes, 8);
  T_EQ_INT(c.level[12].kind, CS_KIND_UNSET);  /* the preset's default */
  T_EQ_INT(cs_config_check(&c, 21, &cd), CS_OK);

  /* responses and constraints */
  if (T_EQ_U64(s->nresponses, 2))
    T_CHECK(!strcmp(s->responses[0], "hit_rate") && !strcmp(s->responses[1], "osm_reads"));
  if (T_EQ_U64(s->nconstraints, 4)) {
    const sw_constraint *k = s->constraints;
    T_CHECK(!strcmp(k[0].lhs, "lines") && !strcmp(k[0].op, ">=") && !strcmp(k[0].rhs, "ways"));
    T_CHECK(!strcmp(k[0].text, "lines >= ways"));
    T_CHECK(!strcmp(k[1].lhs, "depth") && !strcmp(k[1].op, "<=") && !strcmp(k[1].rhs, "9"));
    T_CHECK(!strcmp(k[1].text, "depth<=9"));
    T_CHECK(!strcmp(k[2].lhs, "line_nodes") && !strcmp(k[2].op, "!=") && !strcmp(k[2].rhs, "8"));
    T_CHECK(!strcmp(k[3].lhs, "65536") && !strcmp(k[3].op, ">") && !strcmp(k[3].rhs, "lines"));
  }
}

static void test_full(void) {
  sw_diag d;
  sw_spec *s = parse(FULL_YAML, &d);
  if (T_CHECK(s != NULL)) check_full(s);
  sw_spec_free(s);
  s = parse(FULL_JSON, &d);
  if (T_CHECK(s != NULL)) check_full(s);
  sw_spec_free(s);

  /* A single camera mapping is a one-level factor; == between two
  ** non-numeric factors is allowed. */
  s = parse("name: c\ntrace:\n  scene: bunny\n  camera: {name: side, eye: [3, 0, 0], "
            "target: [0, 0, 0], up: [0, 0, 1], fov: 1e1}\n"
            "constraints: \"preset != policy\"\n", &d);
  if (T_CHECK(s != NULL) && T_EQ_U64(s->ncamera, 1)) {
    T_CHECK(!strcmp(s->camera[0].name, "side") && s->camera[0].fov == 10);
    T_EQ_U64(s->nconstraints, 1);
  }
  sw_spec_free(s);

  /* Aliases: a shared list read twice is fine where levels do not repeat. */
  s = parse("name: al\ntrace:\n  scene: [a, b]\n  depth: &d [3, 4]\ncache:\n  lines: [1k]\n"
            "  levels: {0: &c {lines: 8}, 1: *c}\n", &d);
  if (T_CHECK(s != NULL)) {
    T_CHECK(levels_are(&s->trace[SW_T_DEPTH], LV("3", "4")));
    if (T_EQ_U64(s->noverride, 2)) T_CHECK(!strcmp(s->override_spec[1], "1:lines=8"));
  }
  sw_spec_free(s);
}

/* ---- 5. errors ---- */

typedef struct ecase {
  const char *text;
  sw_status st;
  size_t line;
  const char *phrase;            /* must occur in the message */
} ecase;

#define BASE "name: e\ntrace:\n  scene: teapot\n"   /* lines 1-3 */

static const ecase ecases[] = {
  /* syntax */
  {"name: e\ntrace: {scene: [teapot\n", SW_E_SYNTAX, 3, "syntax error"},
  {"name: e\ntrace: {scene: x}\nname2: \xff\n", SW_E_SYNTAX, 3, "syntax error: invalid"},
  {"name: e\ntrace: {scene: x}\ncache: a: b\n", SW_E_SYNTAX, 3,
   "syntax error: mapping values are not allowed"},
  {BASE "---\nname: f\n", SW_E_SYNTAX, 5, "second YAML document"},
  {"", SW_E_SYNTAX, 1, "empty document"},
  {"# only a comment\n", SW_E_SYNTAX, 1, "empty document"},
  {BASE "cache: {levels: {0: [[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]}}\n", SW_E_SYNTAX, 4,
   "nested more than 16"},
  {"name: e\ntrace:\n  scene: \"\\x01\"\n\t\n", SW_E_SYNTAX, 4, "syntax error"},
  /* the root */
  {"- name: e\n", SW_E_VALUE, 1, "expected a mapping with name and trace, found a list"},
  {"just text\n", SW_E_VALUE, 1, "found a single value"},
  {BASE "foo: 1\n", SW_E_KEY, 4, "unknown key 'foo' (known: name, trace, cache, responses"},
  {BASE "name: f\n", SW_E_KEY, 4, "key 'name' given twice (first on line 1)"},
  {"trace:\n  scene: teapot\n", SW_E_KEY, 1, "missing key 'name'"},
  {"name: e\ncache: {}\n", SW_E_KEY, 1, "missing key 'trace'"},
  {"name: e\ntrace:\n  depth: 5\n", SW_E_KEY, 2, "trace: missing key 'scene'"},
  {"name: e f\ntrace: {scene: a}\n", SW_E_VALUE, 1, "name 'e f' is not 1..63 characters"},
  {"name: a234567890123456789012345678901234567890123456789012345678901234\n"
   "trace: {scene: a}\n", SW_E_VALUE, 1, "is not 1..63"},
  {"name: [e]\ntrace: {scene: a}\n", SW_E_VALUE, 1, "name: expected a single value, found a list"},
  {"name: e\ntrace: [scene]\n", SW_E_VALUE, 2, "trace: expected a mapping"},
  {"name: e\ntrace:\n", SW_E_VALUE, 2, "trace: expected a mapping"},
  {BASE "cache: [lines]\n", SW_E_VALUE, 4, "cache: expected a mapping"},
  /* keys of the sections */
  {BASE "  deph: 5\n", SW_E_KEY, 4, "trace: unknown key 'deph' (known: scene, depth,"},
  {BASE "  depth: 5\n  depth: 6\n", SW_E_KEY, 5, "trace: key 'depth' given twice (first on line 4)"},
  {BASE "cache:\n  line: 5\n", SW_E_KEY, 5, "cache: unknown key 'line' (known: preset,"},
  {BASE "cache:\n  ways: 8\n  ways: 4\n", SW_E_KEY, 6, "key 'ways' given twice"},
  /* empty factors */
  {BASE "  depth: []\n", SW_E_EMPTY, 4, "depth: empty list"},
  {BASE "  depth:\n", SW_E_EMPTY, 4, "depth: no level given"},
  {BASE "  res: ~\n", SW_E_EMPTY, 4, "res: no level given"},
  {"name: e\ntrace:\n  scene: []\n", SW_E_EMPTY, 3, "scene: empty list"},
  {BASE "  camera: []\n", SW_E_EMPTY, 4, "camera: empty list"},
  {BASE "  camera:\n", SW_E_EMPTY, 4, "camera: no level given"},
  {BASE "cache:\n  levels:\n", SW_E_EMPTY, 5, "levels: no override given"},
  {BASE "cache:\n  levels:\n    4: {}\n", SW_E_EMPTY, 6, "levels 4: empty mapping"},
  {BASE "responses:\n", SW_E_EMPTY, 4, "responses: nothing given"},
  {BASE "constraints: ~\n", SW_E_EMPTY, 4, "constraints: nothing given"},
  {BASE "cache:\n  lines: []\n", SW_E_EMPTY, 5, "lines: empty list"},
  {BASE "cache:\n  levels: {}\n", SW_E_EMPTY, 5, "levels: empty mapping"},
  {BASE "responses: []\n", SW_E_EMPTY, 4, "responses: empty list"},
  {BASE "constraints: []\n", SW_E_EMPTY, 4, "constraints: empty list"},
  /* wrong types */
  {BASE "  depth: {a: 1}\n", SW_E_VALUE, 4, "depth: expected a level or a list of levels, found a mapping"},
  {BASE "  depth: [5,\n    [6]]\n", SW_E_VALUE, 5, "depth: level 2 is a list"},
  {BASE "  depth: [5, '']\n", SW_E_VALUE, 4, "depth '' is not an integer"},
  {BASE "  depth:\n    - 5\n    -\n", SW_E_VALUE, 6, "depth: level 2 is empty"},
  {BASE "  solid: [true]\n", SW_E_VALUE, 4, "solid: expected true or false, found a list"},
  {BASE "  solid: 1\n", SW_E_VALUE, 4, "solid: '1' is not true or false"},
  /* duplicate levels */
  {BASE "  depth: [8, 7,\n    8]\n", SW_E_VALUE, 5, "depth: level '8' given twice (first on line 4)"},
  {BASE "cache:\n  lines: [4096,\n    4k]\n", SW_E_VALUE, 6, "lines: level '4096' given twice (first on line 5)"},
  {BASE "cache:\n  policy: [lru, LRU]\n", SW_E_VALUE, 5, "policy: level 'lru' given twice"},
  {"name: e\ntrace:\n  scene: [a, b, a]\n", SW_E_VALUE, 3, "scene: level 'a' given twice"},
  {BASE "  traversal: [shortstack:4, shortstack:04]\n", SW_E_VALUE, 4, "level 'shortstack:4' given twice"},
  {BASE "  depth: &x 5\n  res: 1x1\n  tile: *x\n  units: [*x, *x]\n", SW_E_VALUE, 4,
   "units: level '5' given twice"},
  /* out of range and unknown words */
  {BASE "  depth: 0\n", SW_E_VALUE, 4, "depth '0' is not an integer in 1..21"},
  {BASE "  depth: 22\n", SW_E_VALUE, 4, "depth '22' is not an integer in 1..21"},
  {BASE "  depth: 8.0\n", SW_E_VALUE, 4, "depth '8.0' is not an integer"},
  {BASE "  depth: -3\n", SW_E_VALUE, 4, "depth '-3'"},
  {BASE "  res: 0x480\n", SW_E_VALUE, 4, "res '0x480' is not WxH with sides in 1..65535"},
  {BASE "  res: 65536x1\n", SW_E_VALUE, 4, "res '65536x1'"},
  {BASE "  res: 640X480\n", SW_E_VALUE, 4, "res '640X480'"},
  {BASE "  res: 640x\n", SW_E_VALUE, 4, "res '640x'"},
  {BASE "  tile: 0\n", SW_E_VALUE, 4, "tile '0' is not an integer in 1..65536"},
  {BASE "  units: 65536\n", SW_E_VALUE, 4, "units '65536' is not an integer in 1..65535"},
  {BASE "  assign: rows\n", SW_E_VALUE, 4, "assign 'rows' is not block, interleave or octant"},
  {BASE "  traversal: shortstack:0\n", SW_E_VALUE, 4, "N of shortstack:N is not in 1..64"},
  {BASE "  traversal: shortstack:65\n", SW_E_VALUE, 4, "N of shortstack:N is not in 1..64"},
  {BASE "  traversal: shortstack\n", SW_E_VALUE, 4, "traversal 'shortstack' is not ordered"},
  {BASE "  precision: half\n", SW_E_VALUE, 4, "precision 'half' is not float, double, fixed or exact"},
  {BASE "  scene: ' x'\n", SW_E_KEY, 4, "key 'scene' given twice"},
  {"name: e\ntrace:\n  scene: ' x'\n", SW_E_VALUE, 3, "starts or ends with a space"},
  {"name: e\ntrace:\n  scene: 01234567890123456789012345678901234567890123456789012345678901234567890123456789"
   "012345678901234567890123456789012345678901234567890123456789012345678901234567890123456789"
   "01234567890123456789012345678901234567890123456789012345678901234567890123456789012345\n", SW_E_VALUE, 3, "is longer than 255 bytes"},
  {"name: e\ntrace:\n  scene: \"a\\tb\"\n", SW_E_VALUE, 3, "holds a control byte"},
  {BASE "cache:\n  preset: thesis:4096\n", SW_E_VALUE, 5, "give the size under lines"},
  {BASE "cache:\n  preset: Thesis\n", SW_E_VALUE, 5, "preset 'Thesis' is not thesis, naive or uniform"},
  {BASE "cache:\n  lines: 0\n", SW_E_VALUE, 5, "lines '0' is not an integer in 1..4294967296"},
  {BASE "cache:\n  lines: 4194305k\n", SW_E_VALUE, 5, "lines '4194305k'"},
  {BASE "cache:\n  lines: 99999999999999999999999\n", SW_E_VALUE, 5, "lines '9999"},
  {BASE "cache:\n  ways: 0\n", SW_E_VALUE, 5, "(write 'full' for one set)"},
  {BASE "cache:\n  ways: Full\n", SW_E_VALUE, 5, "ways 'Full' is not 'full'"},
  {BASE "cache:\n  policy: [lru, lfu]\n", SW_E_VALUE, 5, "unknown policy 'lfu' (known: lru, fifo"},
  {BASE "cache:\n  line_nodes: 2\n", SW_E_VALUE, 5, "line_nodes '2' is not 1 or 8"},
  {BASE "cache:\n  index: high\n", SW_E_VALUE, 5, "index 'high' is not low or xor"},
  /* cameras */
  {BASE "  camera: front\n", SW_E_VALUE, 4, "camera 1: 'front' is not 'default' or a mapping"},
  {BASE "  camera: [[default]]\n", SW_E_VALUE, 4, "camera 1: expected 'default' or a mapping, found a list"},
  {BASE "  camera: [default, default]\n", SW_E_VALUE, 4, "camera: level 'default' given twice"},
  {BASE "  camera:\n    - {name: a, eye: [0,0,3], target: [0,0,0], up: [0,1,0], fov: 40}\n"
   "    - {name: a, eye: [0,0,4], target: [0,0,0], up: [0,1,0], fov: 40}\n",
   SW_E_VALUE, 6, "camera: level 'a' given twice (first on line 5)"},
  {BASE "  camera: {name: a, eye: [0,0,3], target: [0,0,0], up: [0,1,0], fov: 40, roll: 0}\n",
   SW_E_KEY, 4, "camera: unknown key 'roll' (known: name, eye, target, up, fov, ortho)"},
  {BASE "  camera: {name: a, eye: [0,0,3], eye: [0,0,3], target: [0,0,0], up: [0,1,0], fov: 40}\n",
   SW_E_KEY, 4, "camera: key 'eye' given twice"},
  {BASE "  camera: {name: a, target: [0,0,0], up: [0,1,0], fov: 40}\n", SW_E_KEY, 4,
   "camera 1: missing key 'eye'"},
  {BASE "  camera: {eye: [0,0,3], target: [0,0,0], up: [0,1,0], fov: 40}\n", SW_E_KEY, 4,
   "camera 1: missing key 'name'"},
  {BASE "  camera: {name: a, eye: [0,0,3], target: [0,0,0], up: [0,1,0]}\n", SW_E_KEY, 4,
   "missing key 'fov' (perspective) or 'ortho'"},
  {BASE "  camera:\n    name: a\n    eye: [0,0,3]\n    target: [0,0,0]\n    up: [0,1,0]\n"
   "    fov: 40\n    ortho: 2\n", SW_E_KEY, 10, "fov and ortho exclude each other (fov on line 9)"},
  {BASE "  camera: {name: default, eye: [0,0,3], target: [0,0,0], up: [0,1,0], fov: 40}\n",
   SW_E_VALUE, 4, "camera name 'default' is tracegen's default framing"},
  {BASE "  camera: {name: 'a b', eye: [0,0,3], target: [0,0,0], up: [0,1,0], fov: 40}\n",
   SW_E_VALUE, 4, "camera name 'a b' is not"},
  {BASE "  camera: {name: a, eye: [0,0], target: [0,0,0], up: [0,1,0], fov: 40}\n",
   SW_E_VALUE, 4, "camera eye: expected a list of 3 numbers"},
  {BASE "  camera: {name: a, eye: [0,0,3], target: 0, up: [0,1,0], fov: 40}\n",
   SW_E_VALUE, 4, "camera target: expected a list of 3 numbers"},
  {BASE "  camera: {name: a, eye: [0,0,x], target: [0,0,0], up: [0,1,0], fov: 40}\n",
   SW_E_VALUE, 4, "camera eye: 'x' is not a finite number"},
  {BASE "  camera: {name: a, eye: [0,0,.inf], target: [0,0,0], up: [0,1,0], fov: 40}\n",
   SW_E_VALUE, 4, "camera eye: '.inf' is not a finite number"},
  {BASE "  camera: {name: a, eye: [0,0,1e999], target: [0,0,0], up: [0,1,0], fov: 40}\n",
   SW_E_VALUE, 4, "'1e999' is not a finite number"},
  {BASE "  camera: {name: a, eye: [0,0,3], target: [0,0,0], up: [0,1,0], fov: 180}\n",
   SW_E_VALUE, 4, "camera 'a': fov '180' is not in (0, 180) degrees"},
  {BASE "  camera: {name: a, eye: [0,0,3], target: [0,0,0], up: [0,1,0], fov: 0}\n",
   SW_E_VALUE, 4, "fov '0' is not in (0, 180)"},
  {BASE "  camera: {name: a, eye: [0,0,3], target: [0,0,0], up: [0,1,0], ortho: -1}\n",
   SW_E_VALUE, 4, "camera 'a': ortho '-1' is not a view height > 0"},
  {BASE "  camera: {name: a, eye: [1,2,3], target: [1,2,3], up: [0,1,0], fov: 40}\n",
   SW_E_VALUE, 4, "camera 'a': eye and target coincide"},
  {BASE "  camera: {name: a, eye: [0,0,3], target: [0,0,0], up: [0,0,2], fov: 40}\n",
   SW_E_VALUE, 4, "camera 'a': up is parallel to the view direction"},
  {BASE "  camera: {name: a, eye: [0,0,3], target: [0,0,0], up: [0,0,0], fov: 40}\n",
   SW_E_VALUE, 4, "up is parallel to the view direction (or zero)"},
  /* overrides */
  {BASE "cache:\n  levels:\n    a-b: bypass\n", SW_E_KEY, 6, "levels: 'a-b' is not a depth D or a range D-E"},
  {BASE "cache:\n  levels:\n    21: bypass\n", SW_E_VALUE, 6, "levels: '21': depths are 0..20"},
  {BASE "cache:\n  levels:\n    5-3: bypass\n", SW_E_VALUE, 6, "levels: range '5-3' is empty"},
  {BASE "cache:\n  levels:\n    0-3: bypass\n    3-5: infinite\n", SW_E_KEY, 7,
   "levels: depth 3 given twice (first on line 6)"},
  {BASE "cache:\n  levels:\n    0-3: none\n", SW_E_VALUE, 6, "levels 0-3: 'none' is not bypass, infinite or a mapping"},
  {BASE "cache:\n  levels:\n    0-3: [bypass]\n", SW_E_VALUE, 6, "levels 0-3: expected bypass, infinite or a mapping"},
  {BASE "cache:\n  levels:\n    4-9: {lines: 96, ways: 8}\n", SW_E_VALUE, 6,
   "levels: depths 4-9: sets 12 (lines 96 / ways 8) is not a power of two"},
  {BASE "cache:\n  levels:\n    4-9:\n      lines: 64\n      policy: lfu\n", SW_E_VALUE, 8,
   "levels: unknown policy 'lfu' (known: lru,"},
  {BASE "cache:\n  levels:\n    4-9:\n      lines: 64\n      ways: 0\n", SW_E_VALUE, 8,
   "levels: ways 0: write 'full'"},
  {BASE "cache:\n  levels:\n    4-9:\n      lines: x\n", SW_E_VALUE, 7,
   "levels: lines 'x' is not an integer"},
  {BASE "cache:\n  levels:\n    4:\n      kind: bypass\n      lines: 8\n", SW_E_KEY, 6,
   "levels: depth 4: key 'lines' does not apply to a bypass level"},
  {BASE "cache:\n  levels:\n    4: {lines: 8, size: 3}\n", SW_E_KEY, 6,
   "levels 4: unknown key 'size' (known: kind, lines, ways,"},
  {BASE "cache:\n  levels:\n    4: {lines: 8, lines: 16}\n", SW_E_KEY, 6,
   "levels 4: key 'lines' given twice"},
  {BASE "cache:\n  levels:\n    4: {lines: '8,ways=2'}\n", SW_E_VALUE, 6,
   "levels 4: lines '8,ways=2' is not a valid value"},
  {BASE "cache:\n  levels:\n    4: {lines: [8]}\n", SW_E_VALUE, 6, "lines: expected a single value, found a list"},
  {BASE "cache:\n  levels: infinite\n", SW_E_VALUE, 5, "levels: expected a mapping from depths"},
  /* responses */
  {BASE "responses: [hit_rate, hits, hit_rate]\n", SW_E_VALUE, 4, "responses: response 'hit_rate' given twice"},
  {BASE "responses: [hitrate]\n", SW_E_VALUE, 4, "unknown response 'hitrate' (known: accesses,"},
  {BASE "responses: {a: 1}\n", SW_E_VALUE, 4, "responses: expected a list"},
  {BASE "responses: [hits, '']\n", SW_E_VALUE, 4, "unknown response ''"},
  {BASE "responses:\n  - hits\n  -\n", SW_E_VALUE, 6, "responses: item 2 is empty"},
  /* constraints */
  {BASE "constraints: [\"lines >= way\"]\n", SW_E_VALUE, 4, "constraint 'lines >= way': unknown factor 'way'"},
  {BASE "constraints: [\"camera == scene\"]\n", SW_E_VALUE, 4, "unknown factor 'camera'"},
  {BASE "constraints: [\"lines = ways\"]\n", SW_E_VALUE, 4, "bad operator '='"},
  {BASE "constraints: [\"lines => ways\"]\n", SW_E_VALUE, 4, "bad operator '=>'"},
  {BASE "constraints: [\"lines <> ways\"]\n", SW_E_VALUE, 4, "bad operator '<>'"},
  {BASE "constraints: [\"lines === ways\"]\n", SW_E_VALUE, 4, "bad operator '==='"},
  {BASE "constraints: [\"lines ways\"]\n", SW_E_VALUE, 4, "no operator after 'lines'"},
  {BASE "constraints: [\"lines <\"]\n", SW_E_VALUE, 4, "is not 'A OP B'"},
  {BASE "constraints: [\"lines < ways tile\"]\n", SW_E_VALUE, 4, "unexpected 'tile' after"},
  {BASE "constraints: [\"1 < 2\"]\n", SW_E_VALUE, 4, "constraint '1 < 2' names no factor"},
  {BASE "constraints: [\"scene < 3\"]\n", SW_E_VALUE, 4, "< orders numbers only, and 'scene'"},
  {BASE "constraints: [\"lines == policy\"]\n", SW_E_VALUE, 4, "compares the numeric lines with the non-numeric 'policy'"},
  {BASE "constraints: [\"lines < 99999999999999999999\"]\n", SW_E_VALUE, 4, "is not an integer in 0..2^64-1"},
  {BASE "constraints:\n  - lines >= ways\n  - lines>=ways\n", SW_E_VALUE, 6,
   "constraint 'lines>=ways' given twice (first on line 5)"},
  {BASE "constraints: [[lines]]\n", SW_E_VALUE, 4, "constraints: expected a single value"},
  {BASE "constraints: {lines: ways}\n", SW_E_VALUE, 4, "constraints: expected a list"},
  {BASE "constraints: [\"lines >= ways\\x01\"]\n", SW_E_VALUE, 4, "holds a control byte"},
  {BASE "constraints: [\"lines >=                                                       "
   "                                                                                     "
   "                    ways\"]\n", SW_E_VALUE, 4, "is longer than 159 bytes"},
  {BASE "constraints: [\"\tlines\t>=\tways\t\"]\nfoo: 1\n", SW_E_KEY, 5, "unknown key 'foo'"},
};

static void test_errors(void) {
  for (size_t i = 0; i < sizeof ecases / sizeof ecases[0]; i++) {
    const ecase *e = &ecases[i];
    sw_spec *s = (sw_spec *)&s;         /* must be reset to NULL */
    sw_diag d;
    memset(&d, 0, sizeof d);
    sw_status st = sw_spec_parse(e->text, strlen(e->text), "t.yaml", &s, &d);
    char head[32];
    snprintf(head, sizeof head, "t.yaml:%zu: ", e->line);
    int ok = st == e->st && d.status == e->st && s == NULL && one_line(&d) &&
             strstr(d.msg, e->phrase) != NULL &&
             !strncmp(d.msg, head, strlen(head));
    if (!T_CHECK(ok))
      fprintf(stderr, "  case %zu: want %s '%s...%s', got %s '%s'\n--- text:\n%s---\n", i,
              status_names[e->st], head, e->phrase, (int)st < NSTATUS ? status_names[st] : "?",
              d.msg, e->text);
    if (st == SW_OK) sw_spec_free(s);
  }

  /* Bytes the string cases cannot hold: a NUL in a value. */
  static const char nul[] = "name: e\ntrace:\n  scene: \"a\\0b\"\n";
  sw_spec *s;
  sw_diag d;
  T_EQ_INT(sw_spec_parse(nul, sizeof nul - 1, "t.yaml", &s, &d), SW_E_VALUE);
  T_CHECK(strstr(d.msg, "t.yaml:3: scene: value holds a NUL byte") != NULL);

  /* Too many anchors. */
  size_t cap = 64 + 1100 * 32, n = 0;
  char *big = malloc(cap);
  n += (size_t)snprintf(big + n, cap - n, "name: e\ntrace:\n  scene:\n");
  for (int i = 0; i < 1100; i++) n += (size_t)snprintf(big + n, cap - n, "    - &a%d s%d\n", i, i);
  T_EQ_INT(sw_spec_parse(big, n, "t.yaml", &s, &d), SW_E_VALUE);
  T_CHECK(strstr(d.msg, "t.yaml:1028: more than 1024 anchors") != NULL);
  free(big);

  /* Bad arguments. */
  T_EQ_INT(sw_spec_parse(NULL, 3, "t.yaml", &s, &d), SW_E_ARG);
  T_EQ_INT(sw_spec_parse("", 0, "t.yaml", NULL, &d), SW_E_ARG);
  T_EQ_INT(sw_spec_parse(NULL, 0, NULL, &s, &d), SW_E_SYNTAX);
  T_CHECK(!strncmp(d.msg, "<sweep>:1: empty document", 25));
  /* A NULL diag is allowed. */
  T_EQ_INT(sw_spec_parse("x: [", 4, "t.yaml", &s, NULL), SW_E_SYNTAX);
  /* A control byte in the name is not copied into the message. */
  T_EQ_INT(sw_spec_parse("- a", 3, "bad\nname", &s, &d), SW_E_VALUE);
  T_CHECK(one_line(&d) && !strncmp(d.msg, "bad?name:1: ", 12));
}

/* ---- 6. random specs ---- */

/* The writer's output buffer. */
typedef struct wbuf { char *s; size_t n, cap; } wbuf;

static void wput(wbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void wput(wbuf *b, const char *fmt, ...) {
  va_list ap;
  if (!b->s) b->s = malloc(b->cap = 256);
  for (;;) {
    va_start(ap, fmt);
    int k = vsnprintf(b->s + b->n, b->cap - b->n, fmt, ap);
    va_end(ap);
    if ((size_t)k < b->cap - b->n) { b->n += (size_t)k; return; }
    b->cap = b->cap * 2 + (size_t)k + 64;
    b->s = realloc(b->s, b->cap);
  }
}

/* One level to write: its text in the file and the normalized form the
** reader must store. */
typedef struct wlevel { char text[64], norm[64]; } wlevel;

/* A random number 1..hi written with leading zeros at times; `suffix`
** allows k/K/M spellings of multiples of 1024. */
static void rand_int(wlevel *l, uint64_t v, int suffix) {
  snprintf(l->norm, sizeof l->norm, "%llu", (unsigned long long)v);
  int form = (int)t_randn(4);
  if (suffix && v % 1048576 == 0 && form == 0)
    snprintf(l->text, sizeof l->text, "%lluM", (unsigned long long)(v / 1048576));
  else if (suffix && v % 1024 == 0 && form <= 1)
    snprintf(l->text, sizeof l->text, "%llu%c", (unsigned long long)(v / 1024),
             t_randn(2) ? 'k' : 'K');
  else if (form == 2)
    snprintf(l->text, sizeof l->text, "0%llu", (unsigned long long)v);
  else
    snprintf(l->text, sizeof l->text, "%llu", (unsigned long long)v);
}

/* A random level of trace factor f (SW_T_*) or cache factor 100 + c. */
static void rand_level(int f, wlevel *l) {
  static const char *assign[] = {"block", "interleave", "octant"};
  static const char *prec[] = {"float", "double", "fixed", "exact"};
  static const char *preset[] = {"thesis", "naive", "uniform"};
  static const char *pol[][2] = {{"lru", "LRU"}, {"srrip", "SRRIP"}, {"fifo", "Fifo"},
                                 {"opt", "opt"}, {"drrip", "dRRIP"}};
  uint64_t v;
  switch (f) {
  case SW_T_SCENE:
    v = t_randn(1000);
    snprintf(l->norm, sizeof l->norm, "scene %llu.off", (unsigned long long)v);
    snprintf(l->text, sizeof l->text, "'scene %llu.off'", (unsigned long long)v);
    return;
  case SW_T_DEPTH: rand_int(l, 1 + t_randn(21), 0); return;
  case SW_T_RES: {
    uint64_t w = 1 + t_randn(65535), h = 1 + t_randn(65535);
    snprintf(l->norm, sizeof l->norm, "%llux%llu", (unsigned long long)w, (unsigned long long)h);
    snprintf(l->text, sizeof l->text, "%s%llux%llu", t_randn(2) ? "0" : "",
             (unsigned long long)w, (unsigned long long)h);
    return;
  }
  case SW_T_TILE: rand_int(l, 1 + t_randn(65536), 0); return;
  case SW_T_UNITS: rand_int(l, 1 + t_randn(65535), 0); return;
  case SW_T_ASSIGN: snprintf(l->text, sizeof l->text, "%s", assign[t_randn(3)]); break;
  case SW_T_TRAVERSAL:
    v = t_randn(8);
    if (v < 5) {
      snprintf(l->text, sizeof l->text, "%s", v < 2 ? "ordered" : v < 4 ? "thesis" : "restart");
      break;
    }
    v = 1 + t_randn(64);
    snprintf(l->norm, sizeof l->norm, "shortstack:%llu", (unsigned long long)v);
    snprintf(l->text, sizeof l->text, "shortstack:%s%llu", t_randn(2) ? "0" : "",
             (unsigned long long)v);
    return;
  case SW_T_PRECISION: snprintf(l->text, sizeof l->text, "%s", prec[t_randn(4)]); break;
  case 100 + SW_C_PRESET: snprintf(l->text, sizeof l->text, "%s", preset[t_randn(3)]); break;
  case 100 + SW_C_LINES:
    v = t_randn(2) ? (uint64_t)1 << t_randn(33) : 1 + t_randn(100000);
    rand_int(l, v, 1);
    return;
  case 100 + SW_C_WAYS:
    if (t_randn(4) == 0) { snprintf(l->text, sizeof l->text, "full"); break; }
    rand_int(l, (uint64_t)1 << t_randn(13), 1);
    return;
  case 100 + SW_C_POLICY:
    v = t_randn(5);
    snprintf(l->norm, sizeof l->norm, "%s", pol[v][0]);
    snprintf(l->text, sizeof l->text, "%s", pol[v][t_randn(2)]);
    return;
  case 100 + SW_C_LINE_NODES: rand_int(l, t_randn(2) ? 8 : 1, 0); return;
  case 100 + SW_C_INDEX: snprintf(l->text, sizeof l->text, "%s", t_randn(2) ? "low" : "xor"); break;
  }
  snprintf(l->norm, sizeof l->norm, "%s", l->text);
}

/* Write `n` distinct random levels of factor f (by normalized form) into
** lv; returns how many it found (fewer when the factor has few values). */
static size_t rand_levels(int f, wlevel *lv, size_t n) {
  size_t got = 0;
  for (int tries = 0; got < n && tries < 200; tries++) {
    rand_level(f, &lv[got]);
    int dup = 0;
    for (size_t j = 0; j < got; j++) dup |= !strcmp(lv[j].norm, lv[got].norm);
    if (!dup) got++;
  }
  return got;
}

/* Write a factor key and its levels, block or flow style; *line is the
** current line count, *dupline gets the line of the last level. */
static void write_factor(wbuf *b, const char *key, const wlevel *lv, size_t n, int style,
                         size_t *line, size_t *lastline) {
  if (style == 0 && n == 1) {
    wput(b, "  %s: %s\n", key, lv[0].text);
    *lastline = *line;
    (*line)++;
  } else if (style <= 1) {
    wput(b, "  %s: [", key);
    for (size_t i = 0; i < n; i++) wput(b, "%s%s", i ? ", " : "", lv[i].text);
    wput(b, "]\n");
    *lastline = *line;
    (*line)++;
  } else {
    wput(b, "  %s:\n", key);
    (*line)++;
    for (size_t i = 0; i < n; i++) {
      wput(b, "    - %s\n", lv[i].text);
      *lastline = *line;
      (*line)++;
    }
  }
}

/* One random spec.  The factors of each section are written in a random
** order; a factor is left out at times (then its default must appear).
** With `dup`, one factor gets one of its levels again in another
** spelling, and the parse must fail on that line. */
static void random_spec(int dup) {
  static const char *trace_def[SW_T_NTRACE] = {NULL, "8", "640x480", "2", "1", "block",
                                               "ordered", "double"};
  static const char *cache_def[SW_C_NCACHE] = {"thesis", "4096", "full", "lru", "1", "low"};
  wlevel lv[SW_T_NTRACE + SW_C_NCACHE][6];
  size_t nl[SW_T_NTRACE + SW_C_NCACHE] = {0};
  int order[SW_T_NTRACE + SW_C_NCACHE];
  wbuf b = {0};
  size_t line = 1, dupline = 0, last = 0;
  int dupf = -1;
  if (dup) dupf = (int)t_randn(SW_T_NTRACE + SW_C_NCACHE);

  wput(&b, "name: r%llu\ntrace:\n", (unsigned long long)t_randn(1000));
  line = 3;
  for (int sec = 0; sec < 2; sec++) {
    int nf = sec ? SW_C_NCACHE : SW_T_NTRACE, base = sec ? SW_T_NTRACE : 0;
    if (sec) { wput(&b, "cache:\n"); line++; }
    for (int i = 0; i < nf; i++) order[i] = i;
    for (int i = nf - 1; i > 0; i--) {
      int j = (int)t_randn((uint64_t)i + 1), t = order[i];
      order[i] = order[j];
      order[j] = t;
    }
    for (int k = 0; k < nf; k++) {
      int f = order[k], idx = base + f;
      if (idx < 0 || idx >= (int)(sizeof nl / sizeof nl[0])) continue; /* (for gcc's bounds warning) */
      const char *key = sec ? sw_cache_factor_name(f) : sw_trace_factor_name(f);
      int present = (!sec && f == SW_T_SCENE) || idx == dupf || t_randn(3) != 0;
      if (!present) continue;
      nl[idx] = rand_levels(sec ? 100 + f : f, lv[idx], 1 + t_randn(5));
      size_t n = nl[idx];
      wlevel all[7];
      memcpy(all, lv[idx], n * sizeof all[0]);
      if (idx == dupf) {
        /* a level again, spelled as the writer spells it anew */
        all[n] = lv[idx][t_randn(n)];
        char *t = all[n].text;
        if ((t[0] >= '0' && t[0] <= '9') || t[0] == '\'') {
          /* the same level in another spelling: a leading 0, or a blank
          ** before the quote (not part of the scalar) */
          memmove(t + 1, t, strlen(t) + 1);
          t[0] = t[1] == '\'' ? ' ' : '0';
        }
        n++;
      }
      write_factor(&b, key, all, n, (int)t_randn(3), &line, &last);
      if (idx == dupf) dupline = last;
    }
  }
  sw_spec *s = NULL;
  sw_diag d;
  sw_status st = sw_spec_parse(b.s, b.n, "r.yaml", &s, &d);
  if (dup) {
    char head[32];
    snprintf(head, sizeof head, "r.yaml:%zu: ", dupline);
    if (!T_CHECK(st == SW_E_VALUE && !strncmp(d.msg, head, strlen(head)) &&
                 strstr(d.msg, "given twice")))
      fprintf(stderr, "  want %s...given twice, got '%s'\n--- text:\n%s---\n", head, d.msg, b.s);
  } else if (!T_EQ_INT(st, SW_OK)) {
    fprintf(stderr, "  %s\n--- text:\n%s---\n", d.msg, b.s);
  } else {
    for (int idx = 0; idx < SW_T_NTRACE + SW_C_NCACHE; idx++) {
      const sw_factor *f = idx < SW_T_NTRACE ? &s->trace[idx] : &s->cache[idx - SW_T_NTRACE];
      const char *def = idx < SW_T_NTRACE ? trace_def[idx] : cache_def[idx - SW_T_NTRACE];
      int ok;
      if (!nl[idx]) {
        ok = f->n == 1 && !strcmp(f->v[0], def);
      } else {
        ok = f->n == nl[idx];
        for (size_t i = 0; ok && i < f->n; i++) ok = !strcmp(f->v[i], lv[idx][i].norm);
      }
      if (!T_CHECK(ok)) {
        fprintf(stderr, "  factor %d differs; text:\n%s---\n", idx, b.s);
        break;
      }
    }
  }
  sw_spec_free(s);
  free(b.s);
}

static void test_random(void) {
  for (int i = 0; i < 400; i++) random_spec(0);
  for (int i = 0; i < 200; i++) random_spec(1);
}

/* ---- 7. golden files ---- */

static void dump_factor(FILE *f, const char *name, const sw_factor *x) {
  fprintf(f, "%s:", name);
  for (size_t i = 0; i < x->n; i++) fprintf(f, " [%s]", x->v[i]);
  fputc('\n', f);
}

/* The spec as text: a line per factor (levels in brackets), camera,
** override, response and constraint. */
static char *dump(const sw_spec *s) {
  char *out = NULL;
  size_t len = 0;
  FILE *f = open_memstream(&out, &len);
  fprintf(f, "name %s\n", s->name);
  for (int i = 0; i < SW_T_NTRACE; i++) dump_factor(f, sw_trace_factor_name(i), &s->trace[i]);
  for (size_t i = 0; i < s->ncamera; i++) {
    const sw_camera *c = &s->camera[i];
    if (c->is_default) { fprintf(f, "camera %s default\n", c->name); continue; }
    fprintf(f, "camera %s %s eye=%g,%g,%g target=%g,%g,%g up=%g,%g,%g %s=%g\n", c->name,
            c->ortho ? "ortho" : "perspective", c->eye[0], c->eye[1], c->eye[2], c->target[0],
            c->target[1], c->target[2], c->up[0], c->up[1], c->up[2], c->ortho ? "height" : "fov",
            c->fov);
  }
  fprintf(f, "solid %d\n", s->solid);
  for (int i = 0; i < SW_C_NCACHE; i++) dump_factor(f, sw_cache_factor_name(i), &s->cache[i]);
  for (size_t i = 0; i < s->noverride; i++) fprintf(f, "override %s\n", s->override_spec[i]);
  for (size_t i = 0; i < s->nresponses; i++) fprintf(f, "response %s\n", s->responses[i]);
  for (size_t i = 0; i < s->nconstraints; i++)
    fprintf(f, "constraint %s %s %s (%s)\n", s->constraints[i].lhs, s->constraints[i].op,
            s->constraints[i].rhs, s->constraints[i].text);
  fclose(f);
  return out;
}

static void test_golden(void) {
  char path[4096], other[4096];
  int good = 0, bad = 0;
  struct dirent **ents;
  int m = scandir(GOLDEN "/good", &ents, NULL, alphasort);
  T_CHECK(m > 0);
  for (int i = 0; i < m; i++) {
    const char *nm = ents[i]->d_name;
    if (t_ends_with(nm, ".yaml") || t_ends_with(nm, ".json")) {
      sw_spec *s;
      sw_diag d;
      snprintf(path, sizeof path, "%s/good/%s", GOLDEN, nm);
      snprintf(other, sizeof other, "%s/good/%.*s.dump", GOLDEN, (int)(strlen(nm) - 5), nm);
      char *want = t_slurp(other, NULL);
      if (!T_CHECK(want != NULL)) fprintf(stderr, "  missing %s\n", other);
      sw_status st = sw_spec_load(path, &s, &d);
      if (!T_EQ_INT(st, SW_OK)) fprintf(stderr, "  %s\n", d.msg);
      if (st == SW_OK) {
        T_CHECK(!strcmp(s->path, path));
        char *got = dump(s);
        if (want && !T_CHECK(!strcmp(got, want)))
          fprintf(stderr, "  %s: dump differs:\n%s--- want:\n%s", nm, got, want);
        /* Every override is a compact spec that cachesim takes. */
        cs_config c;
        cs_diag cd;
        cs_config_init(&c, "g");
        for (size_t k = 0; k < s->noverride; k++)
          T_EQ_INT(cs_level_apply(&c, s->override_spec[k], &cd), CS_OK);
        free(got);
        sw_spec_free(s);
      }
      free(want);
      good++;
    }
    free(ents[i]);
  }
  free(ents);

  m = scandir(GOLDEN "/bad", &ents, NULL, alphasort);
  T_CHECK(m > 0);
  for (int i = 0; i < m; i++) {
    const char *nm = ents[i]->d_name;
    if (t_ends_with(nm, ".yaml") || t_ends_with(nm, ".json")) {
      sw_spec *s;
      sw_diag d;
      char stname[32], head[4200];
      if (!t_bad_expect(GOLDEN "/bad", nm, path, sizeof path, stname, head, sizeof head)) {
        free(ents[i]);
        continue;
      }
      int st_want = status_of(stname);
      T_CHECK(st_want > 0);
      memset(&d, 0, sizeof d);
      sw_status st = sw_spec_load(path, &s, &d);
      /* The phrase may stop short of the message's end. */
      int ok = (int)st == st_want && (int)d.status == st_want && one_line(&d) &&
               !strncmp(d.msg, head, strlen(head));
      if (!T_CHECK(ok))
        fprintf(stderr, "  %s: want %s '%s', got %s '%s'\n", nm, stname, head,
                (int)st < NSTATUS ? status_names[st] : "?", d.msg);
      if (st == SW_OK) sw_spec_free(s);
      bad++;
    }
    free(ents[i]);
  }
  free(ents);
  T_CHECK(good >= 3);
  T_CHECK(bad >= 10);
}

/* ---- 8. files ---- */

static void test_files(void) {
  sw_spec *s = (sw_spec *)&s;
  sw_diag d;
  T_EQ_INT(sw_spec_load(GOLDEN "/no-such-file.yaml", &s, &d), SW_E_IO);
  T_CHECK(s == NULL && one_line(&d) && strstr(d.msg, "no-such-file.yaml: cannot open: ") != NULL);
  T_EQ_INT(sw_spec_load(GOLDEN, &s, &d), SW_E_IO);
  T_CHECK(strstr(d.msg, "cannot read") != NULL);
  T_EQ_INT(sw_spec_load(NULL, &s, &d), SW_E_ARG);
  T_EQ_INT(sw_spec_load(GOLDEN "/good/minimal.yaml", NULL, &d), SW_E_ARG);
  sw_spec_free(NULL);
  sw_plan_free(NULL);

  /* A file larger than the first read buffer, in a temporary file: 3000
  ** scenes, the last one given twice. */
  char tmp[] = "/tmp/test_spec_XXXXXX";
  int fd = mkstemp(tmp);
  if (T_CHECK(fd >= 0)) {
    FILE *f = fdopen(fd, "w");
    fprintf(f, "name: big\ntrace:\n  scene:\n");
    for (int i = 0; i < 3000; i++) fprintf(f, "    - mesh%04d.off\n", i);
    fflush(f);
    T_EQ_INT(sw_spec_load(tmp, &s, &d), SW_OK);
    if (s) T_EQ_U64(s->trace[SW_T_SCENE].n, 3000);
    sw_spec_free(s);
    fprintf(f, "    - mesh2999.off\n");
    fclose(f);
    T_EQ_INT(sw_spec_load(tmp, &s, &d), SW_E_VALUE);
    T_CHECK(strstr(d.msg, ":3004: scene: level 'mesh2999.off' given twice (first on line 3003)"));
    /* beyond SW_SPEC_MAX_BYTES (4 MiB), from a file and from memory */
    size_t big = ((size_t)4 << 20) + 1;
    char *text = malloc(big);
    memset(text, ' ', big);
    f = fopen(tmp, "w");
    fwrite(text, 1, big, f);
    fclose(f);
    T_EQ_INT(sw_spec_load(tmp, &s, &d), SW_E_VALUE);
    T_CHECK(one_line(&d) && strstr(d.msg, ": larger than the 4 MiB a sweep file may be"));
    T_EQ_INT(sw_spec_parse(text, big, "m.yaml", &s, &d), SW_E_VALUE);
    T_CHECK(!strcmp(d.msg, "m.yaml: larger than the 4 MiB a sweep file may be"));
    T_EQ_INT(sw_spec_parse(text, big - 1, "m.yaml", &s, &d), SW_E_SYNTAX);  /* empty */
    free(text);
    unlink(tmp);
  }

  /* A name that sw_spec.path cannot hold. */
  char name[1100];
  memset(name, 'a', sizeof name - 1);
  name[sizeof name - 1] = 0;
  T_EQ_INT(sw_spec_parse("", 0, name, &s, &d), SW_E_ARG);
  T_CHECK(one_line(&d) && strstr(d.msg, "file name longer than 1023 bytes"));
  name[1023] = 0;
  T_EQ_INT(sw_spec_parse("name: a\ntrace: {scene: b}\n", 25, name, &s, &d), SW_OK);
  if (s) T_CHECK(!strcmp(s->path, name));
  sw_spec_free(s);
}

int main(void) {
  test_names();
  test_defaults();
  test_normalize();
  test_full();
  test_errors();
  test_random();
  test_golden();
  test_files();
  return t_done();
}
