/*
** test_config.c: tests of cachesim's design points (cs.h part 2,
** cachesim/config.c; the format is cachesim/config.md).
**
** The parts:
**   1. Levels: defaults, and cs_level_check against a naive reference
**      geometry rule over random geometries.
**   2. Configs: effective levels, cs_config_check, cs_config_bytes against
**      a sum written out here.
**   3. Presets.
**   4. The compact --level form: every target, every error class, and the
**      config left untouched by a failed spec.
**   5. Config files from strings: the example of config.md, JSON, a single
**      top-level config, and one case per error class with its status and
**      its line number.
**   6. Round trips: random configs written as YAML (block and flow) and as
**      --level specs by an independent writer here must read back equal.
**   7. Golden files under tests/golden/config: every good/NAME.yaml|json
**      must read and dump (dump() below) exactly as good/NAME.dump; every
**      bad/NAME.yaml must fail as bad/NAME.err says: one line
**      "STATUS LINE: PHRASE", the status's enum name, then the text the
**      message must hold right after "PATH:".
*/
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cs.h"
#include "t.h"

#define GOLDEN OCTRACE_TESTDATA "/golden/config"

/* ---- helpers ---- */

static const char *status_names[] = {
  "CS_OK", "CS_E_NOMEM", "CS_E_ARG", "CS_E_IO", "CS_E_SYNTAX", "CS_E_KEY", "CS_E_VALUE",
  "CS_E_GEOMETRY", "CS_E_POLICY", "CS_E_LEVEL", "CS_E_TRACE", "CS_E_LIMIT"};

static int status_of(const char *name) {
  for (size_t i = 0; i < sizeof status_names / sizeof status_names[0]; i++)
    if (!strcmp(status_names[i], name)) return (int)i;
  return -1;
}

/* A message is one line. */
static int one_line(const cs_diag *d) { return d->msg[0] && !strchr(d->msg, '\n'); }

/* Do two levels mean the same cache?  Fields a kind does not use are not
** compared. */
static int level_eq(const cs_level_cfg *a, const cs_level_cfg *b) {
  if (a->kind != b->kind) return 0;
  if (a->kind == CS_KIND_UNSET || a->kind == CS_KIND_BYPASS) return 1;
  if (a->line_nodes != b->line_nodes) return 0;
  if (a->kind == CS_KIND_INFINITE) return 1;
  return a->lines == b->lines && a->ways == b->ways && a->policy == b->policy &&
         a->index == b->index && a->tag_bits == b->tag_bits && a->data_bits == b->data_bits &&
         a->seed == b->seed;
}

static int config_eq(const cs_config *a, const cs_config *b) {
  if (strcmp(a->name, b->name) || a->unified != b->unified || a->has_l2 != b->has_l2) return 0;
  for (int d = 0; d < CS_MAX_LEVELS; d++)
    if (!level_eq(&a->level[d], &b->level[d])) return 0;
  if (!level_eq(&a->deflt, &b->deflt)) return 0;
  if (a->unified && !level_eq(&a->unified_cfg, &b->unified_cfg)) return 0;
  if (a->has_l2 && !level_eq(&a->l2, &b->l2)) return 0;
  return 1;
}

/* A cache level written out field by field (independent of the library's
** defaults, which test_defaults checks once). */
static cs_level_cfg mk(uint64_t lines, uint64_t ways, const char *policy, uint32_t line_nodes,
                       int idx, uint32_t tag, uint32_t data, uint64_t seed) {
  cs_level_cfg l;
  memset(&l, 0, sizeof l);
  l.kind = CS_KIND_CACHE;
  l.lines = lines;
  l.ways = ways;
  l.policy = policy ? cs_policy_find(policy) : NULL;
  l.line_nodes = line_nodes;
  l.index = idx;
  l.tag_bits = tag;
  l.data_bits = data;
  l.seed = seed;
  return l;
}
/* A default cache of `lines` lines and `ways` ways. */
static cs_level_cfg mkc(uint64_t lines, uint64_t ways) {
  return mk(lines, ways, NULL, 1, CS_INDEX_LOW, 32, 16, 1);
}
static cs_level_cfg mkk(int kind) {
  cs_level_cfg l;
  memset(&l, 0, sizeof l);
  l.kind = kind;
  l.line_nodes = 1;
  return l;
}

static void empty_config(cs_config *c, const char *name) {
  memset(c, 0, sizeof *c);
  snprintf(c->name, sizeof c->name, "%s", name);
}

static cs_status parse(const char *text, cs_config **c, size_t *n, cs_diag *d) {
  return cs_config_parse(text, strlen(text), "t.yaml", c, n, d);
}

/* text must fail with status st and a message "t.yaml:LINE: ...PHRASE...". */
static void expect_err(const char *text, cs_status st, size_t line, const char *phrase,
                       int srcline) {
  cs_config *c = (cs_config *)1;
  size_t n = 7;
  cs_diag d;
  memset(&d, 0, sizeof d);
  cs_status got = parse(text, &c, &n, &d);
  char head[32];
  snprintf(head, sizeof head, "t.yaml:%zu: ", line);
  int ok = got == st && d.status == st && c == NULL && n == 0 && one_line(&d) &&
           !strncmp(d.msg, head, strlen(head)) && strstr(d.msg, phrase);
  if (!T_CHECK(ok))
    fprintf(stderr, "  (test line %d) want %s '%s%s', got %s '%s'\n", srcline,
            status_names[st], head, phrase, got < 12 ? status_names[got] : "?", d.msg);
  if (got == CS_OK) free(c);
}
#define EXPECT_ERR(text, st, line, phrase) expect_err(text, st, line, phrase, __LINE__)

/* Apply spec to a copy of *c: it must fail with st and phrase, and leave
** the copy untouched. */
static void expect_apply_err(const cs_config *c, const char *spec, cs_status st, const char *phrase,
                             int srcline) {
  cs_config t;
  memcpy(&t, c, sizeof t);       /* padding too: compared below */
  cs_diag d;
  memset(&d, 0, sizeof d);
  cs_status got = cs_level_apply(&t, spec, &d);
  int ok = got == st && d.status == st && one_line(&d) && strstr(d.msg, phrase) &&
           !memcmp(&t, c, sizeof t);
  if (!T_CHECK(ok))
    fprintf(stderr, "  (test line %d) spec '%s': want %s '%s', got %s '%s'\n", srcline, spec,
            status_names[st], phrase, got < 12 ? status_names[got] : "?", d.msg);
}
#define EXPECT_APPLY_ERR(c, spec, st, phrase) expect_apply_err(c, spec, st, phrase, __LINE__)

static void apply_ok(cs_config *c, const char *spec) {
  cs_diag d;
  cs_status st = cs_level_apply(c, spec, &d);
  if (!T_EQ_INT(st, CS_OK)) fprintf(stderr, "  spec '%s': %s\n", spec, d.msg);
}

/* ---- 1. levels ---- */

static void test_defaults(void) {
  cs_level_cfg l;
  memset(&l, 0xa5, sizeof l);
  cs_level_default(&l);
  cs_level_cfg want = mk(1, 0, NULL, 1, CS_INDEX_LOW, 32, 16, 1);
  T_CHECK(level_eq(&l, &want));
  T_EQ_U64(cs_level_sets(&l), 1);
  T_EQ_INT(cs_level_check(&l, NULL), CS_OK);
}

/* The geometry rule written naively: divisibility by multiplying back,
** powers of two by enumeration. */
static cs_status naive_geometry(uint64_t lines, uint64_t ways, int idx) {
  if (lines == 0 || lines > (1ull << 32)) return CS_E_GEOMETRY;
  uint64_t w = ways ? ways : lines;
  if (w > lines) return CS_E_GEOMETRY;
  uint64_t sets = lines / w;
  if (sets * w != lines) return CS_E_GEOMETRY;
  if (idx == CS_INDEX_LOW) {
    int pow2 = 0;
    for (int k = 0; k < 64; k++)
      if (sets == 1ull << k) pow2 = 1;
    if (!pow2) return CS_E_GEOMETRY;
  }
  return CS_OK;
}

static void test_level_check(void) {
  cs_diag d;
  cs_level_cfg l;
  /* Hand-picked cases, one per rule. */
  l = mkc(4096, 8);
  T_EQ_INT(cs_level_check(&l, &d), CS_OK);
  T_EQ_U64(cs_level_sets(&l), 512);
  l = mkc(0, 0);
  T_EQ_INT(cs_level_check(&l, &d), CS_E_GEOMETRY);
  T_CHECK(strstr(d.msg, "lines 0 not in 1..4294967296") != NULL);
  T_EQ_U64(cs_level_sets(&l), 0);
  l = mkc((1ull << 32) + 1, 0);
  T_EQ_INT(cs_level_check(&l, &d), CS_E_GEOMETRY);
  l = mkc(1ull << 32, 0);
  T_EQ_INT(cs_level_check(&l, &d), CS_OK);
  l = mkc(8, 16);
  T_EQ_INT(cs_level_check(&l, &d), CS_E_GEOMETRY);
  T_CHECK(strstr(d.msg, "ways 16 > lines 8") != NULL);
  l = mkc(100, 8);
  T_EQ_INT(cs_level_check(&l, &d), CS_E_GEOMETRY);
  T_CHECK(strstr(d.msg, "not a multiple of ways 8") != NULL);
  l = mkc(24, 8);
  T_EQ_INT(cs_level_check(&l, &d), CS_E_GEOMETRY);
  T_CHECK(strstr(d.msg, "sets 3") != NULL && strstr(d.msg, "power of two") != NULL);
  T_EQ_INT(d.status, CS_E_GEOMETRY);
  l.index = CS_INDEX_XOR;
  T_EQ_INT(cs_level_check(&l, &d), CS_OK);
  l = mkc(24, 0);                       /* fully associative: one set */
  T_EQ_INT(cs_level_check(&l, &d), CS_OK);
  l = mkc(64, 8);
  l.line_nodes = 4;
  T_EQ_INT(cs_level_check(&l, &d), CS_E_VALUE);
  l = mkc(64, 8);
  l.index = 2;
  T_EQ_INT(cs_level_check(&l, &d), CS_E_VALUE);
  l = mkc(64, 8);
  l.tag_bits = 65;
  T_EQ_INT(cs_level_check(&l, &d), CS_E_VALUE);
  l = mkc(64, 8);
  l.data_bits = 0;
  T_EQ_INT(cs_level_check(&l, &d), CS_E_VALUE);
  l.data_bits = 4097;
  T_EQ_INT(cs_level_check(&l, &d), CS_E_VALUE);
  l.data_bits = 4096;
  l.tag_bits = 0;
  T_EQ_INT(cs_level_check(&l, &d), CS_OK);
  l = mkk(CS_KIND_UNSET);
  T_EQ_INT(cs_level_check(&l, &d), CS_E_LEVEL);
  l = mkk(CS_KIND_BYPASS);
  l.lines = 0;                          /* a bypass has no geometry */
  T_EQ_INT(cs_level_check(&l, &d), CS_OK);
  l = mkk(CS_KIND_INFINITE);
  T_EQ_INT(cs_level_check(&l, &d), CS_OK);
  l.line_nodes = 3;
  T_EQ_INT(cs_level_check(&l, &d), CS_E_VALUE);
  l = mkk(7);
  T_EQ_INT(cs_level_check(&l, &d), CS_E_VALUE);

  /* Random geometries against the naive rule. */
  for (int i = 0; i < 20000; i++) {
    uint64_t lines = 1 + t_randn(300);
    if (t_randn(4) == 0) {             /* any size; two statements fix the draw order */
      lines = t_rand64();
      lines >>= t_randn(64);
    }
    uint64_t ways = t_randn(5) ? t_randn(40) : lines;
    int idx = (int)t_randn(2);
    l = mkc(lines, ways);
    l.index = idx;
    cs_status got = cs_level_check(&l, &d), want = naive_geometry(lines, ways, idx);
    if (!T_EQ_INT(got, want))
      fprintf(stderr, "  lines %llu ways %llu index %d\n", (unsigned long long)lines,
              (unsigned long long)ways, idx);
    if (got == CS_OK) T_EQ_U64(cs_level_sets(&l) * (ways ? ways : lines), lines);
  }
}

/* ---- 2. configs ---- */

static void test_configs(void) {
  cs_config c;
  cs_diag d;
  memset(&c, 0x5a, sizeof c);
  cs_config_init(&c, "abc");
  T_CHECK(!strcmp(c.name, "abc"));
  T_EQ_INT(c.unified, 0);
  T_EQ_INT(c.has_l2, 0);
  T_EQ_INT(c.deflt.kind, CS_KIND_UNSET);
  for (int k = 0; k < CS_MAX_LEVELS; k++) T_EQ_INT(c.level[k].kind, CS_KIND_UNSET);
  char longname[100];
  memset(longname, 'x', sizeof longname - 1);
  longname[99] = 0;
  cs_config_init(&c, longname);
  T_EQ_U64(strlen(c.name), CS_NAME_MAX);

  /* No levels: depth 0 is reported; a trace of depth 0 needs nothing. */
  cs_config_init(&c, "e");
  T_EQ_INT(cs_config_check(&c, 0, &d), CS_OK);
  T_EQ_INT(cs_config_check(&c, 3, &d), CS_E_LEVEL);
  T_CHECK(!strcmp(d.msg, "config 'e': depth 0 has no cache and no default"));
  T_EQ_INT(cs_config_check(&c, CS_MAX_LEVELS + 1, &d), CS_E_LIMIT);
  T_CHECK(cs_config_level(&c, CS_MAX_LEVELS) == NULL);

  /* Levels 0-2 set: depth 3 is the first hole; a default fills it. */
  for (int k = 0; k < 3; k++) c.level[k] = mkc(8u << k, 0);
  T_EQ_INT(cs_config_check(&c, 3, &d), CS_OK);
  T_EQ_INT(cs_config_check(&c, 5, &d), CS_E_LEVEL);
  T_CHECK(strstr(d.msg, "depth 3 has no cache") != NULL);
  T_EQ_INT(cs_config_level(&c, 4)->kind, CS_KIND_UNSET);
  c.deflt = mkc(100, 4);                /* sets 25: invalid under index low */
  T_CHECK(cs_config_level(&c, 4) == &c.deflt);
  T_CHECK(cs_config_level(&c, 1) == &c.level[1]);
  T_EQ_INT(cs_config_check(&c, 3, &d), CS_OK);    /* the default is not read */
  T_EQ_INT(cs_config_check(&c, 4, &d), CS_E_GEOMETRY);
  T_CHECK(strstr(d.msg, "config 'e': depth 3: ") == d.msg);
  c.deflt = mkc(128, 4);
  T_EQ_INT(cs_config_check(&c, CS_MAX_LEVELS, &d), CS_OK);

  /* Bytes: levels 0-2 have 8, 16, 32 lines, the default 128, at 48 bits a
  ** line; a bypass and an infinite level count nothing; then an L2. */
  c.level[1].data_bits = 80;            /* 112 bits a line */
  c.level[5] = mkk(CS_KIND_BYPASS);
  c.level[6] = mkk(CS_KIND_INFINITE);
  double want = 0;
  for (unsigned depth = 0; depth <= CS_MAX_LEVELS; depth++) {
    if (depth) {
      unsigned k = depth - 1;
      uint64_t lines = k < 3 ? 8u << k : (k == 5 || k == 6) ? 0 : 128;
      want += (double)lines * (k == 1 ? 112 : 48) / 8;
    }
    T_CHECK(cs_config_bytes(&c, depth) == want);
  }
  T_CHECK(cs_config_bytes(&c, 7) == (8 * 6 + 16 * 14 + 32 * 6 + 128 * 6 * 2));
  c.has_l2 = 1;
  c.l2 = mkc(1024, 16);
  T_CHECK(cs_config_bytes(&c, 7) == (8 * 6 + 16 * 14 + 32 * 6 + 128 * 6 * 2) + 1024 * 6);
  T_EQ_INT(cs_config_check(&c, 21, &d), CS_OK);
  c.l2.ways = 3;
  T_EQ_INT(cs_config_check(&c, 21, &d), CS_E_GEOMETRY);
  T_CHECK(strstr(d.msg, "config 'e': l2: ") == d.msg);
  c.l2.kind = CS_KIND_UNSET;
  T_EQ_INT(cs_config_check(&c, 21, &d), CS_E_LEVEL);

  /* Unified: one cache whatever the depth, counted once. */
  cs_config_init(&c, "u");
  c.unified = 1;
  T_EQ_INT(cs_config_check(&c, 4, &d), CS_E_LEVEL);
  c.unified_cfg = mkc(8192, 16);
  T_EQ_INT(cs_config_check(&c, 21, &d), CS_OK);
  T_CHECK(cs_config_level(&c, 9) == &c.unified_cfg);
  T_CHECK(cs_config_bytes(&c, 21) == 8192 * 6);
  T_CHECK(cs_config_bytes(&c, 1) == 8192 * 6);
  c.unified_cfg.lines = 8191;
  T_EQ_INT(cs_config_check(&c, 4, &d), CS_E_GEOMETRY);
  T_CHECK(strstr(d.msg, "config 'u': unified: ") == d.msg);
}

/* ---- 3. presets ---- */

static void test_presets(void) {
  cs_config c, want;
  cs_diag d;
  T_EQ_INT(cs_preset("naive", &c, &d), CS_OK);
  empty_config(&want, "naive");
  want.deflt = mkk(CS_KIND_BYPASS);
  T_CHECK(config_eq(&c, &want));
  T_EQ_INT(cs_config_check(&c, 21, &d), CS_OK);
  T_CHECK(cs_config_bytes(&c, 21) == 0);

  const char *forms[] = {"thesis:4096", "thesis:4k", "thesis:4K"};
  for (int i = 0; i < 3; i++) {
    T_EQ_INT(cs_preset(forms[i], &c, &d), CS_OK);
    empty_config(&want, forms[i]);
    want.level[0] = mkc(1, 0);
    want.level[1] = mkc(8, 0);
    want.level[2] = mkc(64, 0);
    want.level[3] = mkc(512, 0);
    want.deflt = mkc(4096, 0);
    T_CHECK(config_eq(&c, &want));
  }
  /* (1 + 8 + 64 + 512 + 6 * 4096) lines of 48 bits. */
  T_CHECK(cs_config_bytes(&c, 10) == (1 + 8 + 64 + 512 + 6 * 4096) * 6);
  T_EQ_INT(cs_config_check(&c, 21, &d), CS_OK);
  T_EQ_INT(cs_preset("thesis:1M", &c, &d), CS_OK);
  T_EQ_U64(c.deflt.lines, 1048576);
  T_EQ_INT(cs_preset("thesis:4194304k", &c, &d), CS_OK);
  T_EQ_U64(c.deflt.lines, 1ull << 32);

  const char *bad[] = {"thesis:", "thesis:0", "thesis:x", "thesis:4097M", "thesis:-1",
                       "thesis:4 ", "thesis:99999999999999999999"};
  for (int i = 0; i < 7; i++) {
    cs_config keep;
    memset(&keep, 0x33, sizeof keep);
    memcpy(&c, &keep, sizeof c);
    T_EQ_INT(cs_preset(bad[i], &c, &d), CS_E_VALUE);
    T_CHECK(strstr(d.msg, "L must be an integer") != NULL && one_line(&d));
    T_CHECK(!memcmp(&c, &keep, sizeof c));
  }
  T_EQ_INT(cs_preset("Naive", &c, &d), CS_E_VALUE);
  T_CHECK(!strcmp(d.msg, "unknown preset 'Naive' (known: naive, thesis:L)"));
  T_EQ_INT(cs_preset("thesis", &c, &d), CS_E_VALUE);
  T_CHECK(strstr(d.msg, "unknown preset 'thesis'") != NULL);
  T_EQ_INT(cs_preset("thesis:000000000000000000000000000000000000000000000000000000000000004k",
                     &c, &d), CS_E_VALUE);
  T_CHECK(strstr(d.msg, "longer than 63") != NULL);
}

/* ---- 4. the --level form ---- */

static void test_apply(void) {
  cs_config c, want, keep;
  cs_diag d;
  cs_config_init(&c, "cli");
  empty_config(&want, "cli");

  apply_ok(&c, "4-9:lines=4096,ways=8,policy=srrip");
  for (int k = 4; k <= 9; k++) want.level[k] = mk(4096, 8, "srrip", 1, CS_INDEX_LOW, 32, 16, 1);
  apply_ok(&c, "default:lines=4k");
  want.deflt = mkc(4096, 0);
  apply_ok(&c, "0-3:infinite");
  for (int k = 0; k <= 3; k++) want.level[k] = mkk(CS_KIND_INFINITE);
  apply_ok(&c, "5:bypass");
  want.level[5] = mkk(CS_KIND_BYPASS);
  apply_ok(&c, "l2:lines=64k,ways=16");
  want.has_l2 = 1;
  want.l2 = mkc(65536, 16);
  apply_ok(&c, "20:kind=infinite,line_nodes=8");
  want.level[20] = mkk(CS_KIND_INFINITE);
  want.level[20].line_nodes = 8;
  apply_ok(&c, "10-10:lines=24,ways=8,index=xor,line_nodes=8,tag_bits=20,seed=18446744073709551615");
  want.level[10] = mk(24, 8, NULL, 8, CS_INDEX_XOR, 20, 128, UINT64_MAX);
  apply_ok(&c, "11:lines=1M,ways=full,data_bits=7,policy=LRU,kind=cache");
  want.level[11] = mk(1048576, 0, "lru", 1, CS_INDEX_LOW, 32, 7, 1);
  T_CHECK(config_eq(&c, &want));
  T_EQ_INT(cs_config_check(&c, 21, &d), CS_OK);

  /* Errors, each leaving c as it was. */
  memcpy(&keep, &c, sizeof c);
  EXPECT_APPLY_ERR(&c, "4-9", CS_E_SYNTAX, "is not TARGET:SPEC");
  EXPECT_APPLY_ERR(&c, "4:", CS_E_SYNTAX, "nothing after ':'");
  EXPECT_APPLY_ERR(&c, "4:lines=8,,ways=2", CS_E_SYNTAX, "empty key=value pair");
  EXPECT_APPLY_ERR(&c, "4:lines=8,", CS_E_SYNTAX, "empty key=value pair");
  EXPECT_APPLY_ERR(&c, "4:lines=8,ways", CS_E_SYNTAX, "'ways' is not key=value");
  EXPECT_APPLY_ERR(&c, "4:cache", CS_E_VALUE, "'cache' is not bypass, infinite");
  EXPECT_APPLY_ERR(&c, "x:bypass", CS_E_KEY, "'x' is not a depth D or a range D-E");
  EXPECT_APPLY_ERR(&c, "4-:bypass", CS_E_KEY, "is not a depth");
  EXPECT_APPLY_ERR(&c, "-4:bypass", CS_E_KEY, "is not a depth");
  EXPECT_APPLY_ERR(&c, "4-5-6:bypass", CS_E_KEY, "is not a depth");
  EXPECT_APPLY_ERR(&c, "21:bypass", CS_E_VALUE, "depth 21 not in 0..20");
  EXPECT_APPLY_ERR(&c, "3-99:bypass", CS_E_VALUE, "depth 99 not in 0..20");
  EXPECT_APPLY_ERR(&c, "9-4:bypass", CS_E_VALUE, "range '9-4' is empty");
  EXPECT_APPLY_ERR(&c, "123456789012345678901234567890123456789012345:bypass", CS_E_VALUE,
                   "depth 1234567890123456789012345678901234567890... not in 0..20");
  EXPECT_APPLY_ERR(&c, "2-99999999999999999999:bypass", CS_E_VALUE,
                   "depth 99999999999999999999 not in 0..20");
  EXPECT_APPLY_ERR(&c, "4:linez=8", CS_E_KEY, "unknown key 'linez' (known: kind, lines,");
  EXPECT_APPLY_ERR(&c, "4:lines=8,lines=16", CS_E_KEY, "key 'lines' given twice");
  EXPECT_APPLY_ERR(&c, "4:lines=8.5", CS_E_VALUE, "lines '8.5' is not an integer");
  EXPECT_APPLY_ERR(&c, "4:lines=", CS_E_VALUE, "lines '' is not an integer");
  EXPECT_APPLY_ERR(&c, "4:lines=4G", CS_E_VALUE, "lines '4G' is not an integer");
  EXPECT_APPLY_ERR(&c, "4:lines=0", CS_E_GEOMETRY, "depth 4: lines 0 not in");
  EXPECT_APPLY_ERR(&c, "4:lines=4194305k", CS_E_GEOMETRY, "lines 4294968320 not in");
  EXPECT_APPLY_ERR(&c, "4:lines=99999999999999999999", CS_E_GEOMETRY, "not in 1..4294967296");
  EXPECT_APPLY_ERR(&c, "4:lines=8,ways=16", CS_E_GEOMETRY, "ways 16 > lines 8");
  EXPECT_APPLY_ERR(&c, "4-5:lines=100,ways=8", CS_E_GEOMETRY, "depths 4-5: lines 100 is not a multiple");
  EXPECT_APPLY_ERR(&c, "unified:bypass", CS_E_KEY, "which a unified cache excludes");
  EXPECT_APPLY_ERR(&c, "default:lines=24,ways=8", CS_E_GEOMETRY, "default: sets 3");
  EXPECT_APPLY_ERR(&c, "4:ways=0", CS_E_VALUE, "ways 0: write 'full'");
  EXPECT_APPLY_ERR(&c, "4:ways=most", CS_E_VALUE, "ways 'most' is not an integer or 'full'");
  EXPECT_APPLY_ERR(&c, "4:policy=lruu", CS_E_POLICY, "unknown policy 'lruu' (known: lru, fifo");
  EXPECT_APPLY_ERR(&c, "4:line_nodes=2", CS_E_VALUE, "line_nodes '2' is not 1 or 8");
  EXPECT_APPLY_ERR(&c, "4:index=high", CS_E_VALUE, "index 'high' is not low or xor");
  EXPECT_APPLY_ERR(&c, "4:tag_bits=65", CS_E_VALUE, "tag_bits '65'");
  EXPECT_APPLY_ERR(&c, "4:data_bits=0", CS_E_VALUE, "data_bits '0'");
  EXPECT_APPLY_ERR(&c, "4:seed=-1", CS_E_VALUE, "seed '-1'");
  EXPECT_APPLY_ERR(&c, "4:seed=18446744073709551616", CS_E_VALUE, "seed '18446744073709551616'");
  EXPECT_APPLY_ERR(&c, "4:kind=huge", CS_E_VALUE, "kind 'huge' is not cache, bypass or infinite");
  EXPECT_APPLY_ERR(&c, "4:kind=bypass,lines=8", CS_E_KEY,
                   "depth 4: key 'lines' does not apply to a bypass level");
  EXPECT_APPLY_ERR(&c, "4:lines=8,kind=infinite", CS_E_KEY, "does not apply to an infinite level");
  EXPECT_APPLY_ERR(&c, "4: lines=8", CS_E_KEY, "unknown key ' lines'");
  EXPECT_APPLY_ERR(&c, "4:lines=8\nways", CS_E_VALUE, "lines '8?ways' is not an integer");
  T_CHECK(!memcmp(&c, &keep, sizeof c));
  T_EQ_INT(cs_level_apply(&c, NULL, &d), CS_E_ARG);
  T_EQ_INT(cs_level_apply(NULL, "4:bypass", &d), CS_E_ARG);
  T_EQ_INT(cs_level_apply(&c, "4:lines=3", NULL), CS_OK);   /* no diag is fine */
  T_EQ_INT(cs_level_apply(&c, "4:lines=3,ways=2", NULL), CS_E_GEOMETRY);

  /* A control byte in a quoted value does not break the line. */
  char spec[] = "4:policy=a\nb";
  EXPECT_APPLY_ERR(&c, spec, CS_E_POLICY, "unknown policy 'a?b'");

  /* Unified configs take no per-depth levels, and the reverse. */
  cs_config_init(&c, "u");
  apply_ok(&c, "unified:lines=8192,ways=16");
  T_EQ_INT(c.unified, 1);
  cs_level_cfg u = mkc(8192, 16);
  T_CHECK(level_eq(&c.unified_cfg, &u));
  apply_ok(&c, "unified:infinite");
  T_EQ_INT(c.unified_cfg.kind, CS_KIND_INFINITE);
  apply_ok(&c, "l2:lines=64k,ways=16");
  EXPECT_APPLY_ERR(&c, "3:bypass", CS_E_KEY, "depth 3: config 'u' is unified");
  EXPECT_APPLY_ERR(&c, "default:bypass", CS_E_KEY, "default: config 'u' is unified");
  cs_config_init(&c, "d");
  apply_ok(&c, "default:bypass");
  EXPECT_APPLY_ERR(&c, "unified:bypass", CS_E_KEY, "config 'd' has per-depth levels");

  /* On top of a preset. */
  T_EQ_INT(cs_preset("thesis:4096", &c, &d), CS_OK);
  apply_ok(&c, "0-3:policy=fifo");
  T_CHECK(c.level[2].policy == cs_policy_find("fifo"));
  T_EQ_U64(c.level[2].lines, 1);          /* a spec is a whole level */
}

/* ---- 5. files from strings ---- */

static const char *example =
    "configs:\n"                                                    /* 1 */
    "  - name: thesis-4096-8way\n"                                  /* 2 */
    "    preset: thesis:4096          # optional starting point\n"  /* 3 */
    "    default: {lines: 4096, ways: 8, policy: lru}\n"            /* 4 */
    "    levels:\n"                                                 /* 5 */
    "      0-3: {lines: 512, ways: full}\n"                         /* 6 */
    "      4: bypass\n"                                             /* 7 */
    "      5-9: {lines: 4096, ways: 8, policy: srrip, line_nodes: 8, index: xor, tag_bits: 32, "
    "data_bits: 16, seed: 7}\n"                                     /* 8 */
    "      10: infinite\n"                                          /* 9 */
    "    l2: {lines: 65536, ways: 16, policy: lru}\n"               /* 10 */
    "  - name: uni\n"                                               /* 11 */
    "    unified: {lines: 8192, ways: 16}\n";                       /* 12 */

static void test_parse_good(void) {
  cs_config *c;
  size_t n;
  cs_diag d;
  cs_config want;

  T_EQ_INT(parse(example, &c, &n, &d), CS_OK);
  T_EQ_U64(n, 2);
  empty_config(&want, "thesis-4096-8way");
  for (int k = 0; k <= 3; k++) want.level[k] = mkc(512, 0);
  want.level[4] = mkk(CS_KIND_BYPASS);
  for (int k = 5; k <= 9; k++) want.level[k] = mk(4096, 8, "srrip", 8, CS_INDEX_XOR, 32, 16, 7);
  want.level[10] = mkk(CS_KIND_INFINITE);
  want.deflt = mk(4096, 8, "lru", 1, CS_INDEX_LOW, 32, 16, 1);
  want.has_l2 = 1;
  want.l2 = mk(65536, 16, "lru", 1, CS_INDEX_LOW, 32, 16, 1);
  T_CHECK(n >= 1 && config_eq(&c[0], &want));
  empty_config(&want, "uni");
  want.unified = 1;
  want.unified_cfg = mkc(8192, 16);
  T_CHECK(n >= 2 && config_eq(&c[1], &want));
  T_EQ_INT(cs_config_check(&c[0], 21, &d), CS_OK);
  T_EQ_INT(cs_config_check(&c[1], 21, &d), CS_OK);
  free(c);

  /* A single config at top level, in block style; key order is free. */
  const char *single =
      "levels:\n"
      "  0: {lines: 1}\n"
      "  1-20:\n"
      "    ways: 4\n"
      "    lines: 1k\n"
      "    line_nodes: 8\n"
      "name: one\n";
  T_EQ_INT(parse(single, &c, &n, &d), CS_OK);
  T_EQ_U64(n, 1);
  empty_config(&want, "one");
  want.level[0] = mkc(1, 0);
  for (int k = 1; k <= 20; k++) want.level[k] = mk(1024, 4, NULL, 8, CS_INDEX_LOW, 32, 128, 1);
  T_CHECK(n == 1 && config_eq(&c[0], &want));
  free(c);

  /* JSON, tab-indented, with quoted numbers and suffixes. */
  const char *json =
      "{\n"
      "\t\"configs\": [\n"
      "\t\t{\"name\": \"j1\", \"preset\": \"naive\", \"levels\": {\"3\": {\"lines\": \"2k\", "
      "\"ways\": 2}}},\n"
      "\t\t{\"name\": \"j2\", \"default\": \"infinite\", \"l2\": {\"kind\": \"bypass\"}}\n"
      "\t]\n"
      "}\n";
  T_EQ_INT(parse(json, &c, &n, &d), CS_OK);
  T_EQ_U64(n, 2);
  empty_config(&want, "j1");
  want.deflt = mkk(CS_KIND_BYPASS);
  want.level[3] = mkc(2048, 2);
  T_CHECK(n >= 1 && config_eq(&c[0], &want));
  empty_config(&want, "j2");
  want.deflt = mkk(CS_KIND_INFINITE);
  want.has_l2 = 1;
  want.l2 = mkk(CS_KIND_BYPASS);
  T_CHECK(n >= 2 && config_eq(&c[1], &want));
  free(c);

  /* The preset sets the name unless the config names itself; later keys
  ** replace the preset's levels. */
  T_EQ_INT(parse("{name: p, preset: 'thesis:8', levels: {2: bypass}}", &c, &n, &d), CS_OK);
  T_CHECK(n == 1 && !strcmp(c[0].name, "p") && c[0].level[2].kind == CS_KIND_BYPASS &&
          c[0].level[3].lines == 512 && c[0].deflt.lines == 8);
  free(c);

  /* An anchor reused inside one config is fine. */
  T_EQ_INT(parse("name: a\nlevels: {0: &c {lines: 8}, 1: *c}\n", &c, &n, &d), CS_OK);
  T_CHECK(n == 1 && c[0].level[1].lines == 8);
  free(c);

  /* Names may use every allowed character and be 63 long. */
  char names[128];
  snprintf(names, sizeof names, "name: Az09_.:+-%.*s\ndefault: bypass\n", 63 - 9,
           "xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx");
  T_EQ_INT(parse(names, &c, &n, &d), CS_OK);
  T_CHECK(n == 1 && strlen(c[0].name) == 63);
  free(c);
}

static void test_parse_errors(void) {
  /* Syntax. */
  EXPECT_ERR("name: a\n  default: bypass\nx", CS_E_SYNTAX, 2, "syntax error:");
  EXPECT_ERR("configs: [\n{name: a, default: bypass}\n", CS_E_SYNTAX, 3, "syntax error:");
  EXPECT_ERR("", CS_E_SYNTAX, 1, "empty document");
  EXPECT_ERR("# nothing\n", CS_E_SYNTAX, 1, "empty document");
  EXPECT_ERR("\n\n- a\n", CS_E_SYNTAX, 3, "expected a mapping (a config, or configs: [...]), found a list");
  EXPECT_ERR("hello\n", CS_E_SYNTAX, 1, "found a single value");
  EXPECT_ERR("name: a\ndefault: bypass\n---\nname: b\n", CS_E_SYNTAX, 4, "a second YAML document");
  EXPECT_ERR("configs: {name: a}\n", CS_E_SYNTAX, 1, "configs: expected a list of configs");
  EXPECT_ERR("configs:\n  - name: a\n    default: bypass\n  - 5\n", CS_E_SYNTAX, 4,
             "configs: item 2 is not a config mapping");
  EXPECT_ERR("name: a\nlevels: [1, 2]\n", CS_E_SYNTAX, 2, "levels: expected a mapping");
  EXPECT_ERR("name: a\nlevels:\n  4: [1]\n", CS_E_SYNTAX, 3, "depth 4: expected bypass, infinite or a mapping of keys, found a list");
  EXPECT_ERR("name: a\nlevels:\n  4: {lines: [1]}\n", CS_E_SYNTAX, 3, "lines: expected a single value, found a list");
  EXPECT_ERR("name: [a]\n", CS_E_SYNTAX, 1, "name: expected a single value");
  EXPECT_ERR("name: a\n? [x]\n: 1\n", CS_E_SYNTAX, 2, "key: expected a single value");
  EXPECT_ERR("name: a\nlevels: {\"4\": {\"lines\": \"1\\u0000\"}}\n", CS_E_VALUE, 2, "NUL byte");
  EXPECT_ERR("name: a\xff\n", CS_E_SYNTAX, 1, "syntax error: invalid");

  /* Keys. */
  EXPECT_ERR("name: a\ndefault: bypass\ncolour: red\n", CS_E_KEY, 3,
             "unknown key 'colour' in a config (known: name, preset, default, levels, unified, l2)");
  EXPECT_ERR("name: a\ndefault: bypass\nname: b\n", CS_E_KEY, 3, "key 'name' given twice (first on line 1)");
  EXPECT_ERR("name: a\nlevels:\n  4:\n    lines: 8\n    linez: 8\n", CS_E_KEY, 5, "unknown key 'linez'");
  EXPECT_ERR("name: a\nlevels:\n  4:\n    lines: 8\n    lines: 8\n", CS_E_KEY, 5,
             "key 'lines' given twice (first on line 4)");
  EXPECT_ERR("name: a\nlevels:\n  0-3: bypass\n  5: bypass\n  2-4: bypass\n", CS_E_KEY, 5,
             "depth 2 given twice (first on line 3)");
  EXPECT_ERR("name: a\nlevels:\n  4: bypass\n  4: infinite\n", CS_E_KEY, 4, "depth 4 given twice");
  EXPECT_ERR("name: a\nlevels:\n  four: bypass\n", CS_E_KEY, 3, "'four' is not a depth D or a range D-E");
  EXPECT_ERR("configs:\n  - {name: a, default: bypass}\n  - {name: b, default: bypass}\n"
             "  - {name: a, default: bypass}\n", CS_E_KEY, 4,
             "duplicate config name 'a' (first on line 2)");
  EXPECT_ERR("configs:\n  - &x {name: a, default: bypass}\n  - *x\n", CS_E_KEY, 2,
             "configs: item 2 repeats the config of line 2");
  EXPECT_ERR("default: bypass\n", CS_E_KEY, 1, "config has no name");
  EXPECT_ERR("configs:\n  - {default: bypass}\n", CS_E_KEY, 2, "config has no name");
  EXPECT_ERR("name: a\n", CS_E_KEY, 1, "config 'a' defines no cache");
  EXPECT_ERR("name: a\nlevels: {}\n", CS_E_KEY, 1, "config 'a' defines no cache");
  EXPECT_ERR("name: a\nlevels: {3: bypass}\nunified: bypass\n", CS_E_KEY, 3,
             "unified excludes preset, default and levels ('levels' on line 2)");
  EXPECT_ERR("name: a\npreset: naive\nunified: bypass\n", CS_E_KEY, 3, "('preset' on line 2)");
  EXPECT_ERR("configs: [{name: a, default: bypass}]\nname: b\n", CS_E_KEY, 2,
             "unknown key 'name' next to 'configs'");
  EXPECT_ERR("configs: [{name: a, default: bypass}]\nconfigs: []\n", CS_E_KEY, 2,
             "key 'configs' given twice");
  EXPECT_ERR("name: a\nlevels:\n  4: {kind: bypass, lines: 8}\n", CS_E_KEY, 3,
             "depth 4: key 'lines' does not apply to a bypass level");
  EXPECT_ERR("name: a\nlevels:\n  4:\n    kind: infinite\n    line_nodes: 8\n    policy: lru\n",
             CS_E_KEY, 6, "key 'policy' does not apply to an infinite level");

  /* Values. */
  EXPECT_ERR("configs: []\n", CS_E_VALUE, 1, "configs: empty list");
  EXPECT_ERR("name: a\nlevels:\n  21: bypass\n", CS_E_VALUE, 3, "depth 21 not in 0..20");
  EXPECT_ERR("name: a\nlevels:\n  0-25: bypass\n", CS_E_VALUE, 3, "depth 25 not in 0..20");
  EXPECT_ERR("name: a\nlevels:\n  5-2: bypass\n", CS_E_VALUE, 3, "range '5-2' is empty");
  EXPECT_ERR("name: a\nlevels:\n  4:\n    lines: 4096.0\n", CS_E_VALUE, 4, "lines '4096.0' is not an integer");
  EXPECT_ERR("name: a\nlevels:\n  4:\n    lines: 0x10\n", CS_E_VALUE, 4, "lines '0x10'");
  EXPECT_ERR("name: a\nlevels:\n  4:\n    lines: 8\n    ways: all\n", CS_E_VALUE, 5, "ways 'all'");
  EXPECT_ERR("name: a\nlevels:\n  4: {lines: 8, seed: 1.5}\n", CS_E_VALUE, 3, "seed '1.5'");
  EXPECT_ERR("name: a\nlevels:\n  4: {line_nodes: 4}\n", CS_E_VALUE, 3, "line_nodes '4' is not 1 or 8");
  EXPECT_ERR("name: a\nlevels:\n  4: {index: mod}\n", CS_E_VALUE, 3, "index 'mod' is not low or xor");
  EXPECT_ERR("name: a\nlevels:\n  4: {tag_bits: 100}\n", CS_E_VALUE, 3, "tag_bits '100' is not an integer in 0..64");
  EXPECT_ERR("name: a\nlevels:\n  4: {data_bits: 4097}\n", CS_E_VALUE, 3, "data_bits '4097'");
  EXPECT_ERR("name: a\nlevels:\n  4: {kind: ideal}\n", CS_E_VALUE, 3, "kind 'ideal'");
  EXPECT_ERR("name: a\nlevels:\n  4: none\n", CS_E_VALUE, 3, "depth 4: 'none' is not bypass, infinite or a list of keys");
  EXPECT_ERR("name: a\ndefault: \n", CS_E_VALUE, 2, "default: '' is not bypass");
  EXPECT_ERR("name: a b\ndefault: bypass\n", CS_E_VALUE, 1, "config name 'a b' is not 1..63 characters");
  EXPECT_ERR("name: ''\ndefault: bypass\n", CS_E_VALUE, 1, "config name ''");
  EXPECT_ERR("name: xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx\ndefault: bypass\n",
             CS_E_VALUE, 1, "config name 'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx...'");
  EXPECT_ERR("name: a\npreset: thesis:zero\n", CS_E_VALUE, 2,
             "preset 'thesis:zero': L must be an integer in 1..4294967296");
  EXPECT_ERR("name: a\npreset: fast\n", CS_E_VALUE, 2, "unknown preset 'fast' (known: naive, thesis:L)");

  /* Geometry: the level's key line. */
  EXPECT_ERR("name: a\nlevels:\n  4:\n    lines: 100\n    ways: 8\n", CS_E_GEOMETRY, 3,
             "depth 4: lines 100 is not a multiple of ways 8");
  EXPECT_ERR("name: a\nlevels:\n  4-6: {lines: 24, ways: 8}\n", CS_E_GEOMETRY, 3,
             "depths 4-6: sets 3 (lines 24 / ways 8) is not a power of two");
  EXPECT_ERR("name: a\ndefault: {lines: 8, ways: 16}\n", CS_E_GEOMETRY, 2, "default: ways 16 > lines 8");
  EXPECT_ERR("name: a\ndefault: bypass\nl2: {lines: 0}\n", CS_E_GEOMETRY, 3, "l2: lines 0 not in 1..4294967296");
  EXPECT_ERR("name: a\nunified: {lines: 8M, ways: 3}\n", CS_E_GEOMETRY, 2, "unified: lines 8388608");
  EXPECT_ERR("name: a\nunified: {lines: 4194305k}\n", CS_E_GEOMETRY, 2, "lines 4294968320 not in");

  /* Policies. */
  EXPECT_ERR("name: a\nlevels:\n  4:\n    lines: 8\n    policy: lfu\n", CS_E_POLICY, 5,
             "unknown policy 'lfu' (known: lru, fifo, random, plru, bitplru, nru, lip, bip, srrip, brrip, drrip, opt)");

  /* Limits: nesting (the format nests 5 deep) and anchors. */
  cs_config *c;
  size_t n;
  cs_diag d;
  char deep[256];
  snprintf(deep, sizeof deep, "name: a\ndefault: bypass\nl2:\n  %s%s\n", "[[[[[[[[[[[[[[[[",
           "]]]]]]]]]]]]]]]]");
  EXPECT_ERR(deep, CS_E_SYNTAX, 4, "lists and mappings nested more than 16 deep");
  /* 1 + 15 deep passes the first check and fails the shape check. */
  EXPECT_ERR("name: a\ndefault: bypass\nl2:\n  [[[[[[[[[[[[[[[]]]]]]]]]]]]]]]\n", CS_E_SYNTAX, 4,
             "l2: expected bypass, infinite or a mapping of keys, found a list");
  char *big = NULL;
  size_t blen = 0;
  for (int anchors = 1024; anchors <= 1025; anchors++) {
    FILE *f = open_memstream(&big, &blen);
    fputs("configs:\n", f);
    for (int i = 0; i < anchors; i++) fprintf(f, "  - {name: &a%d c%d, preset: naive}\n", i, i);
    fclose(f);
    cs_status st = cs_config_parse(big, blen, "t.yaml", &c, &n, &d);
    if (anchors == 1024) {
      T_EQ_INT(st, CS_OK);
      T_EQ_U64(n, 1024);
      if (st == CS_OK) free(c);
    } else {
      T_EQ_INT(st, CS_E_LIMIT);
      T_CHECK(!strcmp(d.msg, "t.yaml:1026: more than 1024 anchors (&name)"));
    }
    free(big);
  }

  /* Arguments. */
  T_EQ_INT(cs_config_parse(NULL, 3, "x", &c, &n, &d), CS_E_ARG);
  T_EQ_INT(cs_config_parse("a", 1, "x", NULL, &n, &d), CS_E_ARG);
  T_EQ_INT(cs_config_parse("name: a\ndefault: bypass\n", 24, NULL, &c, &n, NULL), CS_OK);
  free(c);
  /* The length is honoured: text past len is not read. */
  T_EQ_INT(cs_config_parse("name: a\ndefault: bypass\ncolour: red\n", 24, "x", &c, &n, &d), CS_OK);
  free(c);
}

/* ---- 6. round trips ---- */

/* A random valid level and its description as key/value pairs. */
typedef struct rlevel {
  cs_level_cfg l;
  int nkeys;
  char key[10][16], val[10][32];
  int word;                      /* 1: written as the word in val[0] */
} rlevel;

static void add_kv(rlevel *r, const char *k, const char *v) {
  snprintf(r->key[r->nkeys], sizeof r->key[0], "%s", k);
  snprintf(r->val[r->nkeys], sizeof r->val[0], "%s", v);
  r->nkeys++;
}

static void rand_level(rlevel *r) {
  char v[32];
  memset(r, 0, sizeof *r);
  unsigned pick = (unsigned)t_randn(6);
  if (pick == 0) {
    r->l = mkk(CS_KIND_BYPASS);
    if (t_randn(2)) { r->word = 1; add_kv(r, "", "bypass"); }
    else add_kv(r, "kind", "bypass");
    return;
  }
  if (pick == 1) {
    r->l = mkk(CS_KIND_INFINITE);
    if (t_randn(2)) { r->word = 1; add_kv(r, "", "infinite"); return; }
    add_kv(r, "kind", "infinite");
    if (t_randn(2)) { r->l.line_nodes = 8; add_kv(r, "line_nodes", "8"); }
    return;
  }
  r->l = mkc(1, 0);
  if (t_randn(3) == 0) add_kv(r, "kind", "cache");
  int xor_ = (int)t_randn(2);
  uint64_t ways = t_randn(3) == 0 ? 0 : 1 + t_randn(32);
  uint64_t sets = xor_ ? 1 + t_randn(5000) : 1ull << t_randn(12);
  if (ways == 0) sets = 1;
  uint64_t lines = sets * (ways ? ways : 1 + t_randn(100000));
  r->l.lines = lines;
  r->l.ways = ways;
  if (lines % 1024 == 0 && t_randn(2)) snprintf(v, sizeof v, "%lluk", (unsigned long long)(lines / 1024));
  else snprintf(v, sizeof v, "%llu", (unsigned long long)lines);
  if (lines != 1 || t_randn(2)) add_kv(r, "lines", v);
  if (ways) { snprintf(v, sizeof v, "%llu", (unsigned long long)ways); add_kv(r, "ways", v); }
  else if (t_randn(2)) add_kv(r, "ways", "full");
  if (xor_) { r->l.index = CS_INDEX_XOR; add_kv(r, "index", "xor"); }
  else if (t_randn(4) == 0) add_kv(r, "index", "low");
  if (t_randn(2)) {
    size_t np = 0;
    while (cs_policy_at(np)) np++;
    r->l.policy = cs_policy_at(t_randn(np));
    add_kv(r, "policy", cs_policy_name(r->l.policy));
  }
  if (t_randn(2)) { r->l.line_nodes = 8; add_kv(r, "line_nodes", "8"); }
  r->l.data_bits = 16 * r->l.line_nodes;
  if (t_randn(3) == 0) {
    r->l.tag_bits = (uint32_t)t_randn(65);
    snprintf(v, sizeof v, "%u", (unsigned)r->l.tag_bits);
    add_kv(r, "tag_bits", v);
  }
  if (t_randn(3) == 0) {
    r->l.data_bits = (uint32_t)(1 + t_randn(4096));
    snprintf(v, sizeof v, "%u", (unsigned)r->l.data_bits);
    add_kv(r, "data_bits", v);
  }
  if (t_randn(3) == 0) {
    r->l.seed = t_rand64();
    snprintf(v, sizeof v, "%llu", (unsigned long long)r->l.seed);
    add_kv(r, "seed", v);
  }
  if (r->nkeys == 0) add_kv(r, "kind", "cache");   /* an empty mapping is legal, but say something */
}

/* Write r as a YAML value (flow or block at `indent`). */
static void put_level_yaml(FILE *f, const rlevel *r, int flow, int indent) {
  if (r->word) { fprintf(f, " %s\n", r->val[0]); return; }
  if (flow) {
    fputs(" {", f);
    for (int i = 0; i < r->nkeys; i++) fprintf(f, "%s%s: %s", i ? ", " : "", r->key[i], r->val[i]);
    fputs("}\n", f);
    return;
  }
  fputs("\n", f);
  for (int i = 0; i < r->nkeys; i++) fprintf(f, "%*s%s: %s\n", indent, "", r->key[i], r->val[i]);
}

/* Write r as the body of a --level spec. */
static void put_level_cli(char *buf, size_t cap, const rlevel *r) {
  size_t n = 0;
  buf[0] = 0;
  if (r->word) { snprintf(buf, cap, "%s", r->val[0]); return; }
  for (int i = 0; i < r->nkeys; i++)
    n += (size_t)snprintf(buf + n, cap - n, "%s%s=%s", i ? "," : "", r->key[i], r->val[i]);
}

static void test_round_trip(void) {
  for (int iter = 0; iter < 300; iter++) {
    int nconf = 1 + (int)t_randn(4);
    cs_config want[4], cli[4];
    char *text = NULL;
    size_t tlen = 0;
    FILE *f = open_memstream(&text, &tlen);
    int wrap = nconf > 1 || t_randn(2);
    if (wrap) fputs("configs:\n", f);
    for (int ci = 0; ci < nconf; ci++) {
      const char *ind = wrap ? "    " : "";
      char name[32], spec[512], body[400];
      rlevel r;
      int flow = (int)t_randn(2);
      snprintf(name, sizeof name, "cfg-%d.%d", iter, ci);
      empty_config(&want[ci], name);
      cs_config_init(&cli[ci], name);
      fprintf(f, "%sname: %s\n", wrap ? "  - " : "", name);
      if (t_randn(5) == 0) {
        rand_level(&r);
        want[ci].unified = 1;
        want[ci].unified_cfg = r.l;
        fprintf(f, "%sunified:", ind);
        put_level_yaml(f, &r, flow, (int)strlen(ind) + 2);
        put_level_cli(body, sizeof body, &r);
        snprintf(spec, sizeof spec, "unified:%s", body);
        apply_ok(&cli[ci], spec);
      } else {
        int any = 0;
        if (t_randn(2)) {
          rand_level(&r);
          want[ci].deflt = r.l;
          fprintf(f, "%sdefault:", ind);
          put_level_yaml(f, &r, flow, (int)strlen(ind) + 2);
          put_level_cli(body, sizeof body, &r);
          snprintf(spec, sizeof spec, "default:%s", body);
          apply_ok(&cli[ci], spec);
          any = 1;
        }
        /* Disjoint ranges in random order of depths. */
        unsigned d = (unsigned)t_randn(3);
        int wrote_levels = 0;
        while (d < CS_MAX_LEVELS && (!any || t_randn(4))) {
          unsigned e = d + (unsigned)t_randn(4);
          if (e >= CS_MAX_LEVELS) e = CS_MAX_LEVELS - 1;
          rand_level(&r);
          for (unsigned k = d; k <= e; k++) want[ci].level[k] = r.l;
          if (!wrote_levels) { fprintf(f, "%slevels:\n", ind); wrote_levels = 1; }
          char target[16];
          if (d == e && t_randn(2)) snprintf(target, sizeof target, "%u", d);
          else snprintf(target, sizeof target, "%u-%u", d, e);
          fprintf(f, "%s  %s:", ind, target);
          put_level_yaml(f, &r, flow, (int)strlen(ind) + 4);
          put_level_cli(body, sizeof body, &r);
          snprintf(spec, sizeof spec, "%s:%s", target, body);
          apply_ok(&cli[ci], spec);
          any = 1;
          d = e + 1 + (unsigned)t_randn(3);
        }
      }
      if (t_randn(3) == 0) {
        rand_level(&r);
        want[ci].has_l2 = 1;
        want[ci].l2 = r.l;
        fprintf(f, "%sl2:", ind);
        put_level_yaml(f, &r, flow, (int)strlen(ind) + 2);
        put_level_cli(body, sizeof body, &r);
        snprintf(spec, sizeof spec, "l2:%s", body);
        apply_ok(&cli[ci], spec);
      }
    }
    fclose(f);
    cs_config *c;
    size_t n;
    cs_diag d;
    cs_status st = cs_config_parse(text, tlen, "rt.yaml", &c, &n, &d);
    if (!T_EQ_INT(st, CS_OK)) {
      fprintf(stderr, "  %s\n--- text:\n%s---\n", d.msg, text);
    } else {
      int ok = T_EQ_U64(n, nconf);
      for (int ci = 0; ok && ci < nconf; ci++) {
        if (!T_CHECK(config_eq(&c[ci], &want[ci]))) fprintf(stderr, "--- text:\n%s---\n", text);
        T_CHECK(config_eq(&cli[ci], &want[ci]));
      }
      free(c);
    }
    free(text);
  }
}

/* ---- 7. golden files ---- */

static void dump_level(FILE *f, const char *what, const cs_level_cfg *l) {
  fprintf(f, "  %s: ", what);
  switch (l->kind) {
  case CS_KIND_BYPASS: fputs("bypass\n", f); return;
  case CS_KIND_INFINITE: fprintf(f, "infinite line_nodes=%u\n", (unsigned)l->line_nodes); return;
  case CS_KIND_CACHE: break;
  default: fprintf(f, "kind %d\n", l->kind); return;
  }
  fprintf(f, "cache lines=%llu ways=", (unsigned long long)l->lines);
  if (l->ways) fprintf(f, "%llu", (unsigned long long)l->ways);
  else fputs("full", f);
  fprintf(f, " policy=%s line_nodes=%u index=%s tag_bits=%u data_bits=%u seed=%llu\n",
          l->policy ? cs_policy_name(l->policy) : "(lru)", (unsigned)l->line_nodes,
          l->index == CS_INDEX_XOR ? "xor" : "low", (unsigned)l->tag_bits, (unsigned)l->data_bits,
          (unsigned long long)l->seed);
}

/* The configs as text: per config its name, then the set levels. */
static char *dump(const cs_config *c, size_t n) {
  char *s = NULL;
  size_t len = 0;
  FILE *f = open_memstream(&s, &len);
  for (size_t i = 0; i < n; i++) {
    fprintf(f, "config %s\n", c[i].name);
    if (c[i].unified) dump_level(f, "unified", &c[i].unified_cfg);
    for (int d = 0; d < CS_MAX_LEVELS; d++) {
      char what[24];
      snprintf(what, sizeof what, "depth %d", d);
      if (c[i].level[d].kind != CS_KIND_UNSET) dump_level(f, what, &c[i].level[d]);
    }
    if (c[i].deflt.kind != CS_KIND_UNSET) dump_level(f, "default", &c[i].deflt);
    if (c[i].has_l2) dump_level(f, "l2", &c[i].l2);
  }
  fclose(f);
  return s;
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
      cs_config *c;
      size_t n;
      cs_diag d;
      snprintf(path, sizeof path, "%s/good/%s", GOLDEN, nm);
      snprintf(other, sizeof other, "%s/good/%.*s.dump", GOLDEN, (int)(strlen(nm) - 5), nm);
      char *want = t_slurp(other, NULL);
      if (!T_CHECK(want != NULL)) fprintf(stderr, "  missing %s\n", other);
      cs_status st = cs_config_load(path, &c, &n, &d);
      if (!T_EQ_INT(st, CS_OK)) fprintf(stderr, "  %s\n", d.msg);
      if (st == CS_OK && want) {
        char *got = dump(c, n);
        if (!T_CHECK(!strcmp(got, want)))
          fprintf(stderr, "  %s: dump differs:\n%s--- want:\n%s", nm, got, want);
        for (size_t k = 0; k < n; k++) {
          if (!T_EQ_INT(cs_config_check(&c[k], CS_MAX_LEVELS, &d), CS_OK))
            fprintf(stderr, "  %s: %s\n", nm, d.msg);
        }
        free(got);
        free(c);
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
      cs_config *c;
      size_t n;
      cs_diag d;
      char stname[32], head[4200];
      if (!t_bad_expect(GOLDEN "/bad", nm, path, sizeof path, stname, head, sizeof head)) {
        free(ents[i]);
        continue;
      }
      int st_want = status_of(stname);
      T_CHECK(st_want > 0);
      memset(&d, 0, sizeof d);
      cs_status st = cs_config_load(path, &c, &n, &d);
      /* The phrase may stop short of the message's end. */
      int ok = (int)st == st_want && (int)d.status == st_want && one_line(&d) &&
               !strncmp(d.msg, head, strlen(head));
      if (!T_CHECK(ok))
        fprintf(stderr, "  %s: want %s '%s', got %s '%s'\n", nm, stname, head,
                st < 12 ? status_names[st] : "?", d.msg);
      if (st == CS_OK) free(c);
      bad++;
    }
    free(ents[i]);
  }
  free(ents);
  T_CHECK(good >= 3);
  T_CHECK(bad >= 10);

  /* Files that cannot be read. */
  cs_config *c;
  size_t n;
  cs_diag d;
  T_EQ_INT(cs_config_load(GOLDEN "/no-such-file.yaml", &c, &n, &d), CS_E_IO);
  T_CHECK(strstr(d.msg, "no-such-file.yaml: cannot open: ") != NULL && one_line(&d));
  T_EQ_INT(cs_config_load(GOLDEN, &c, &n, &d), CS_E_IO);
  T_CHECK(strstr(d.msg, "cannot read") != NULL);
  T_EQ_INT(cs_config_load(NULL, &c, &n, &d), CS_E_ARG);
}

int main(void) {
  test_defaults();
  test_level_check();
  test_configs();
  test_presets();
  test_apply();
  test_parse_good();
  test_parse_errors();
  test_round_trip();
  test_golden();
  return t_done();
}
