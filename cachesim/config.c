/*
** config.c: design points, i.e. what cache every depth of the ray caster
** gets (part 2 of cs.h; the formats are specified in cachesim/config.md).
**
** A design point (cs_config) reaches cachesim in one of three ways, and
** this file holds all three readers and the checks they share:
**
**   - a config file, YAML or JSON (JSON is YAML's flow style), holding one
**     config or a list of them under `configs:`;
**   - the compact command-line form, `--level 4-9:lines=4096,ways=8`, which
**     amends a config already built;
**   - a preset, `naive` or `thesis:L`, which a config file may also name as
**     its starting point.
**
** The three readers turn text into the same structs through one level
** builder (part 4), so that a key means the same thing and is checked the
** same way wherever it is written.  The layout:
**
**   1. Levels: defaults, geometry checks, sets.
**   2. Configs: init, effective level of a depth, whole-config check, size.
**   3. Scalar readers: depth ranges, names, and the message helpers
**      (every message is one line; values quoted in a message are cut
**      short and stripped of control bytes).  The text-level pieces
**      (integers with k/M suffixes, quoting, the range syntax) are
**      formats/text/txt.h's, shared with the sweep file reader.
**   4. The level builder: one key=value at a time, then a final check.
**   5. Presets.
**   6. The compact `--level` form.
**   7. Config files: txt_yaml_load (a check of nesting and anchors on
**      libyaml's event stream, then libyaml's document loader), then the
**      walk of its tree.  txt_ errors become cs_status here.
**
** Strictness.  Every reader rejects what it does not understand: an unknown
** key, a key given twice, a depth given twice, a value that is not of the
** key's type, a key that does not apply to the level's kind.  No input is
** ever read as a default in silence.  Errors carry the cs_status of their
** class (the table in config.md) and one line of text; file errors start
** with "FILE:LINE: ", where LINE is 1-based and names the key or value at
** fault.
**
** YAML documents may alias nodes (`*a`), including into themselves, so the
** file reader never recurses over the tree generically: it walks the fixed
** shape root -> configs -> config -> levels -> level -> scalar, at most six
** nodes deep, whatever the document holds.
*/
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <yaml.h>

#include "cs_internal.h"
#include "txt.h"

/* Deepest nesting of collections a config file may have.  Default 16: the
** format nests 5 deep (root, configs list, config, levels, level), so a
** deeper file is malformed anyway; refusing it early matters because
** libyaml's scanner takes time quadratic in the depth of nested flow
** collections (400 KB of brackets took 90 s).  Checked on the event
** stream before the document is loaded, which stops at the first
** collection too deep. */
#define CS_CONFIG_MAX_NESTING 16

/* Most anchors (&name) a config file may define.  Default 1024: enough to
** name every shared level of a large sweep; libyaml's loader takes time
** quadratic in the number of anchors (50 000 took 12 s).  Beyond it the
** file fails with CS_E_LIMIT. */
#define CS_CONFIG_MAX_ANCHORS 1024

/* Largest config file cs_config_load reads.  Default 64 MiB: a sweep of a
** hundred thousand configs written one per line is about 10 MiB (loading
** takes about 2.5 KB of memory per config, libyaml's tree included); beyond
** the limit the call fails with CS_E_LIMIT instead of trying to load it. */
#define CS_CONFIG_MAX_BYTES ((size_t)64 << 20)

/* ------------------------------------------------------------------------ */
/* 1. Levels                                                                */
/* ------------------------------------------------------------------------ */

void cs_level_default(cs_level_cfg *l) {
  memset(l, 0, sizeof *l);
  l->kind = CS_KIND_CACHE;
  l->lines = 1;
  l->ways = 0;                   /* full */
  l->policy = NULL;              /* LRU */
  l->line_nodes = 1;
  l->index = CS_INDEX_LOW;
  l->tag_bits = 32;
  l->data_bits = 16;
  l->seed = 1;
}

uint64_t cs_level_sets(const cs_level_cfg *l) {
  if (l->lines == 0) return 0;
  if (l->ways == 0) return 1;
  return l->lines / l->ways;
}

/* Check one level.  Steps:
**   1. the kind: unset is an error; bypass needs nothing more; infinite
**      needs only a valid line_nodes;
**   2. the geometry of a cache: 1 <= lines <= CS_MAX_LINES, ways <= lines,
**      ways divides lines, sets a power of two under index low;
**   3. the other fields: line_nodes, index, tag_bits, data_bits.
** Messages name the numbers at fault, without a "FILE:LINE" prefix. */
cs_status cs_level_check(const cs_level_cfg *l, cs_diag *diag) {
  if (!l) return cs_fail(diag, CS_E_ARG, "no level given");

  /* 1. kind */
  switch (l->kind) {
  case CS_KIND_UNSET:
    return cs_fail(diag, CS_E_LEVEL, "level has no cache (kind unset)");
  case CS_KIND_BYPASS:
    return CS_OK;
  case CS_KIND_INFINITE:
  case CS_KIND_CACHE:
    break;
  default:
    return cs_fail(diag, CS_E_VALUE, "unknown level kind %d", l->kind);
  }
  if (l->line_nodes != 1 && l->line_nodes != 8)
    return cs_fail(diag, CS_E_VALUE, "line_nodes %u is not 1 or 8", (unsigned)l->line_nodes);
  if (l->kind == CS_KIND_INFINITE) return CS_OK;

  /* 2. geometry */
  if (l->lines < 1 || l->lines > CS_MAX_LINES)
    return cs_fail(diag, CS_E_GEOMETRY, "lines %llu not in 1..%llu",
                   (unsigned long long)l->lines, (unsigned long long)CS_MAX_LINES);
  if (l->ways > l->lines)
    return cs_fail(diag, CS_E_GEOMETRY, "ways %llu > lines %llu",
                   (unsigned long long)l->ways, (unsigned long long)l->lines);
  if (l->ways && l->lines % l->ways)
    return cs_fail(diag, CS_E_GEOMETRY, "lines %llu is not a multiple of ways %llu",
                   (unsigned long long)l->lines, (unsigned long long)l->ways);
  uint64_t sets = cs_level_sets(l);
  if (l->index == CS_INDEX_LOW && (sets & (sets - 1)))
    return cs_fail(diag, CS_E_GEOMETRY,
                   "sets %llu (lines %llu / ways %llu) is not a power of two, "
                   "which index low needs (index xor takes any count)",
                   (unsigned long long)sets, (unsigned long long)l->lines,
                   (unsigned long long)(l->ways ? l->ways : l->lines));

  /* 3. the other fields */
  if (l->index != CS_INDEX_LOW && l->index != CS_INDEX_XOR)
    return cs_fail(diag, CS_E_VALUE, "unknown index %d", l->index);
  if (l->tag_bits > 64)
    return cs_fail(diag, CS_E_VALUE, "tag_bits %u not in 0..64", (unsigned)l->tag_bits);
  if (l->data_bits < 1 || l->data_bits > 4096)
    return cs_fail(diag, CS_E_VALUE, "data_bits %u not in 1..4096", (unsigned)l->data_bits);
  return CS_OK;
}

/* ------------------------------------------------------------------------ */
/* 2. Configs                                                               */
/* ------------------------------------------------------------------------ */

void cs_config_init(cs_config *c, const char *name) {
  memset(c, 0, sizeof *c);       /* every kind CS_KIND_UNSET, no L2 */
  if (name) {
    size_t n = strlen(name);
    if (n > CS_NAME_MAX) n = CS_NAME_MAX;
    memcpy(c->name, name, n);
  }
}

/* For a unified config every depth reads the one unified cache.  A depth
** that is unset with no default gives level[d] itself (kind unset), so
** that callers can report it; NULL only for d beyond CS_MAX_LEVELS. */
const cs_level_cfg *cs_config_level(const cs_config *c, unsigned d) {
  if (d >= CS_MAX_LEVELS) return NULL;
  if (c->unified) return &c->unified_cfg;
  if (c->level[d].kind == CS_KIND_UNSET && c->deflt.kind != CS_KIND_UNSET) return &c->deflt;
  return &c->level[d];
}

/* Check c for a trace of `depth` depths.  Steps:
**   1. depth must be at most CS_MAX_LEVELS;
**   2. a unified config: the unified cache must be set and valid;
**      otherwise every depth 0..depth-1 must resolve to a set, valid level;
**   3. the L2, when there is one, must be set and valid. */
cs_status cs_config_check(const cs_config *c, unsigned depth, cs_diag *diag) {
  cs_diag d;
  cs_status st;
  /* 1. */
  if (depth > CS_MAX_LEVELS)
    return cs_fail(diag, CS_E_LIMIT, "config '%s': trace depth %u beyond the %d depths of this build",
                   c->name, depth, CS_MAX_LEVELS);
  /* 2. */
  if (c->unified) {
    if (c->unified_cfg.kind == CS_KIND_UNSET)
      return cs_fail(diag, CS_E_LEVEL, "config '%s': the unified cache is not set", c->name);
    if ((st = cs_level_check(&c->unified_cfg, &d)) != CS_OK)
      return cs_fail(diag, st, "config '%s': unified: %s", c->name, d.msg);
  } else {
    for (unsigned k = 0; k < depth; k++) {
      const cs_level_cfg *l = cs_config_level(c, k);
      if (l->kind == CS_KIND_UNSET)
        return cs_fail(diag, CS_E_LEVEL, "config '%s': depth %u has no cache and no default",
                       c->name, k);
      if ((st = cs_level_check(l, &d)) != CS_OK)
        return cs_fail(diag, st, "config '%s': depth %u: %s", c->name, k, d.msg);
    }
  }
  /* 3. */
  if (c->has_l2) {
    if (c->l2.kind == CS_KIND_UNSET)
      return cs_fail(diag, CS_E_LEVEL, "config '%s': the l2 is not set", c->name);
    if ((st = cs_level_check(&c->l2, &d)) != CS_OK)
      return cs_fail(diag, st, "config '%s': l2: %s", c->name, d.msg);
  }
  return CS_OK;
}

static double level_bytes(const cs_level_cfg *l) {
  if (l->kind != CS_KIND_CACHE) return 0;
  return (double)l->lines * ((double)l->tag_bits + (double)l->data_bits) / 8.0;
}

/* A unified cache counts once, not once per depth; the L2, shared by the
** units, counts whole. */
double cs_config_bytes(const cs_config *c, unsigned depth) {
  double b = 0;
  if (depth > CS_MAX_LEVELS) depth = CS_MAX_LEVELS;
  if (c->unified) {
    b = level_bytes(&c->unified_cfg);
  } else {
    for (unsigned k = 0; k < depth; k++) b += level_bytes(cs_config_level(c, k));
  }
  if (c->has_l2) b += level_bytes(&c->l2);
  return b;
}

/* ------------------------------------------------------------------------ */
/* 3. Scalar readers and messages                                           */
/* ------------------------------------------------------------------------ */

/* Quoting of user text in messages (TXT_Q, at most TXT_QUOTE_MAX bytes)
** is txt.h's. */

/* Where messages go: the file name for "FILE:LINE: " prefixes (none for
** the compact form and presets, which have no lines), and the caller's
** diag. */
typedef struct pctx {
  char file[200];                /* cleaned name of the file, when has_file */
  int has_file;                  /* 1: prefix messages with "file:line: " */
  cs_diag *diag;                 /* the caller's, may be NULL */
} pctx;

static cs_status perr(const pctx *p, size_t line, cs_status st, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static cs_status perr(const pctx *p, size_t line, cs_status st, const char *fmt, ...) {
  char msg[sizeof p->diag->msg];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  if (p->has_file) return cs_fail(p->diag, st, "%s:%zu: %s", p->file, line, msg);
  return cs_fail(p->diag, st, "%s", msg);
}

/* A config name: 1..CS_NAME_MAX bytes of [A-Za-z0-9_.:+-]. */
static cs_status check_name(const pctx *p, size_t line, const char *s) {
  txt_qbuf q;
  if (!txt_name_ok(s, CS_NAME_MAX))
    return perr(p, line, CS_E_VALUE,
                "config name '%s' is not 1..%d characters of A-Z a-z 0-9 _ . : + -",
                TXT_Q(q, s), CS_NAME_MAX);
  return CS_OK;
}

/* Read a depth D or a range D-E into [*lo, *hi].  Not of that form:
** CS_E_KEY (it stands where a key does); a depth beyond 0..CS_MAX_LEVELS-1
** or a range with E < D: CS_E_VALUE. */
static cs_status read_range(const pctx *p, size_t line, const char *s, unsigned *lo,
                            unsigned *hi) {
  txt_qbuf q;
  const char *bad = s;
  size_t bn = 0;
  switch (txt_read_range(s, CS_MAX_LEVELS, lo, hi, &bad, &bn)) {
  case TXT_RANGE_OK:
    return CS_OK;
  case TXT_RANGE_FORM:
    return perr(p, line, CS_E_KEY, "'%s' is not a depth D or a range D-E", TXT_Q(q, s));
  case TXT_RANGE_BIG: {
    char buf[TXT_QUOTE_MAX + 1];
    if (bn > TXT_QUOTE_MAX) bn = TXT_QUOTE_MAX;
    memcpy(buf, bad, bn);
    buf[bn] = 0;
    return perr(p, line, CS_E_VALUE, "depth %s%s not in 0..%d", buf,
                bn == TXT_QUOTE_MAX ? "..." : "", CS_MAX_LEVELS - 1);
  }
  case TXT_RANGE_BACKWARD:
    break;
  }
  return perr(p, line, CS_E_VALUE, "range '%s' is empty (write the low depth first)",
              TXT_Q(q, s));
}

/* ------------------------------------------------------------------------ */
/* 4. The level builder                                                     */
/* ------------------------------------------------------------------------ */

/* The keys of a level, in the order messages list them. */
enum {
  K_KIND, K_LINES, K_WAYS, K_POLICY, K_LINE_NODES, K_INDEX, K_TAG_BITS, K_DATA_BITS,
  K_SEED, K_COUNT
};
static const char *const level_keys[K_COUNT] = {
  "kind", "lines", "ways", "policy", "line_nodes", "index", "tag_bits", "data_bits", "seed"};
#define LEVEL_KEY_LIST "kind, lines, ways, policy, line_nodes, index, tag_bits, data_bits, seed"

/* The keys each kind accepts, as bit masks over K_*. */
#define KEYS_CACHE ((1u << K_COUNT) - 1)
#define KEYS_INFINITE ((1u << K_KIND) | (1u << K_LINE_NODES))
#define KEYS_BYPASS (1u << K_KIND)

/* A level being read key by key.  It starts as cs_level_default(); keys
** not given keep those defaults, except data_bits, which follows
** line_nodes (16 bits per node) unless given. */
typedef struct lvb {
  cs_level_cfg l;                /* the level so far */
  unsigned seen;                 /* bit K_*: that key was given */
  size_t line[K_COUNT];          /* where each given key was (files) */
} lvb;

static void lvb_init(lvb *b) {
  memset(b, 0, sizeof *b);
  cs_level_default(&b->l);
}

/* Take one key=value.  Steps:
**   1. find the key (unknown: CS_E_KEY), refuse a repeat (CS_E_KEY);
**   2. read the value by the key's type (CS_E_VALUE, or CS_E_POLICY for an
**      unknown policy); lines and ways out of range are left to the
**      geometry check of lvb_finish, so they fail with CS_E_GEOMETRY. */
static cs_status lvb_key(const pctx *p, lvb *b, const char *key, size_t kline, const char *val,
                         size_t vline) {
  txt_qbuf qk, qv;
  uint64_t v = 0;
  int r, k;
  /* 1. */
  for (k = 0; k < K_COUNT && strcmp(key, level_keys[k]); k++) {}
  if (k == K_COUNT)
    return perr(p, kline, CS_E_KEY, "unknown key '%s' (known: " LEVEL_KEY_LIST ")", TXT_Q(qk, key));
  if (b->seen & (1u << k)) {
    if (p->has_file)
      return perr(p, kline, CS_E_KEY, "key '%s' given twice (first on line %zu)", key, b->line[k]);
    return perr(p, kline, CS_E_KEY, "key '%s' given twice", key);
  }
  b->seen |= 1u << k;
  b->line[k] = kline;

  /* 2. */
  switch (k) {
  case K_KIND:
    if (!strcmp(val, "cache")) b->l.kind = CS_KIND_CACHE;
    else if (!strcmp(val, "bypass")) b->l.kind = CS_KIND_BYPASS;
    else if (!strcmp(val, "infinite")) b->l.kind = CS_KIND_INFINITE;
    else
      return perr(p, vline, CS_E_VALUE, "kind '%s' is not cache, bypass or infinite",
                  TXT_Q(qv, val));
    return CS_OK;
  case K_LINES:
    if (!(r = txt_read_uint(val, 1, &v)))
      return perr(p, vline, CS_E_VALUE, "lines '%s' is not an integer (suffixes k, M allowed)",
                  TXT_Q(qv, val));
    b->l.lines = r == 2 ? UINT64_MAX : v;
    return CS_OK;
  case K_WAYS:
    if (!strcmp(val, "full")) { b->l.ways = 0; return CS_OK; }
    if (!(r = txt_read_uint(val, 1, &v)))
      return perr(p, vline, CS_E_VALUE, "ways '%s' is not an integer or 'full'", TXT_Q(qv, val));
    if (r == 1 && v == 0)
      return perr(p, vline, CS_E_VALUE, "ways 0: write 'full' for a fully associative cache");
    b->l.ways = r == 2 ? UINT64_MAX : v;
    return CS_OK;
  case K_POLICY: {
    const cs_policy_ops *ops = cs_policy_find(val);
    if (!ops) {
      char known[200];
      cs_policy_names(known, sizeof known);
      return perr(p, vline, CS_E_POLICY, "unknown policy '%s' (known: %s)", TXT_Q(qv, val), known);
    }
    b->l.policy = ops;
    return CS_OK;
  }
  case K_LINE_NODES:
    if (txt_read_uint(val, 0, &v) != 1 || (v != 1 && v != 8))
      return perr(p, vline, CS_E_VALUE, "line_nodes '%s' is not 1 or 8", TXT_Q(qv, val));
    b->l.line_nodes = (uint32_t)v;
    return CS_OK;
  case K_INDEX:
    if (!strcmp(val, "low")) b->l.index = CS_INDEX_LOW;
    else if (!strcmp(val, "xor")) b->l.index = CS_INDEX_XOR;
    else return perr(p, vline, CS_E_VALUE, "index '%s' is not low or xor", TXT_Q(qv, val));
    return CS_OK;
  case K_TAG_BITS:
    if (txt_read_uint(val, 0, &v) != 1 || v > 64)
      return perr(p, vline, CS_E_VALUE, "tag_bits '%s' is not an integer in 0..64", TXT_Q(qv, val));
    b->l.tag_bits = (uint32_t)v;
    return CS_OK;
  case K_DATA_BITS:
    if (txt_read_uint(val, 0, &v) != 1 || v < 1 || v > 4096)
      return perr(p, vline, CS_E_VALUE, "data_bits '%s' is not an integer in 1..4096",
                  TXT_Q(qv, val));
    b->l.data_bits = (uint32_t)v;
    return CS_OK;
  case K_SEED:
    if ((r = txt_read_uint(val, 0, &v)) != 1)
      return perr(p, vline, CS_E_VALUE, "seed '%s' is not an integer in 0..2^64-1", TXT_Q(qv, val));
    b->l.seed = v;
    return CS_OK;
  }
  return CS_E_ARG;               /* not reached */
}

/* Finish a level: `what` names it in messages ("depths 4-9", "default").
** Steps:
**   1. every key given must apply to the kind (CS_E_KEY);
**   2. data_bits follows line_nodes unless given;
**   3. cs_level_check, its message prefixed with `what`. */
static cs_status lvb_finish(const pctx *p, lvb *b, size_t line, const char *what,
                            cs_level_cfg *out) {
  cs_diag d;
  cs_status st;
  /* 1. */
  unsigned ok = b->l.kind == CS_KIND_CACHE      ? KEYS_CACHE
                : b->l.kind == CS_KIND_INFINITE ? KEYS_INFINITE
                                                : KEYS_BYPASS;
  for (int k = 0; k < K_COUNT; k++)
    if ((b->seen & ~ok) & (1u << k))
      return perr(p, b->line[k], CS_E_KEY, "%s: key '%s' does not apply to a%s %s level", what,
                  level_keys[k], b->l.kind == CS_KIND_INFINITE ? "n" : "",
                  b->l.kind == CS_KIND_INFINITE ? "infinite" : "bypass");
  /* 2. */
  if (!(b->seen & (1u << K_DATA_BITS))) b->l.data_bits = 16 * b->l.line_nodes;
  /* 3. */
  if ((st = cs_level_check(&b->l, &d)) != CS_OK) return perr(p, line, st, "%s: %s", what, d.msg);
  *out = b->l;
  return CS_OK;
}

/* A level written as one word: bypass or infinite. */
static cs_status level_word(const pctx *p, size_t line, const char *what, const char *w,
                            cs_level_cfg *out) {
  txt_qbuf q;
  cs_level_default(out);
  if (!strcmp(w, "bypass")) out->kind = CS_KIND_BYPASS;
  else if (!strcmp(w, "infinite")) out->kind = CS_KIND_INFINITE;
  else
    return perr(p, line, CS_E_VALUE, "%s: '%s' is not bypass, infinite or a list of keys", what,
                TXT_Q(q, w));
  return CS_OK;
}

/* ------------------------------------------------------------------------ */
/* 5. Presets                                                               */
/* ------------------------------------------------------------------------ */

/* The levels of thesis:L, from the thesis's design: one line for the root
** (depth 0), then depths 1-3 sized to hold their whole depth (8, 64 and
** 512 nodes), then L lines for every deeper depth. */
static const uint64_t thesis_lines[4] = {1, 8, 64, 512};

static cs_status preset(const pctx *p, size_t line, const char *text, cs_config *c) {
  txt_qbuf q;
  cs_config t;
  uint64_t L = 0;
  if (!text) return perr(p, line, CS_E_ARG, "no preset given");
  if (!strcmp(text, "naive")) {
    cs_config_init(&t, text);
    cs_level_default(&t.deflt);
    t.deflt.kind = CS_KIND_BYPASS;
  } else if (!strncmp(text, "thesis:", 7)) {
    if (txt_read_uint(text + 7, 1, &L) != 1 || L < 1 || L > CS_MAX_LINES)
      return perr(p, line, CS_E_VALUE,
                  "preset '%s': L must be an integer in 1..%llu (suffixes k, M allowed)",
                  TXT_Q(q, text), (unsigned long long)CS_MAX_LINES);
    if (strlen(text) > CS_NAME_MAX)
      return perr(p, line, CS_E_VALUE, "preset '%s' longer than %d characters", TXT_Q(q, text),
                  CS_NAME_MAX);
    cs_config_init(&t, text);
    for (int d = 0; d < 4; d++) {
      cs_level_default(&t.level[d]);
      t.level[d].lines = thesis_lines[d];
    }
    cs_level_default(&t.deflt);
    t.deflt.lines = L;
  } else {
    return perr(p, line, CS_E_VALUE, "unknown preset '%s' (known: naive, thesis:L)",
                TXT_Q(q, text));
  }
  *c = t;
  return CS_OK;
}

cs_status cs_preset(const char *text, cs_config *c, cs_diag *diag) {
  pctx p = {.diag = diag};
  return preset(&p, 0, text, c);
}

/* ------------------------------------------------------------------------ */
/* 6. The compact --level form                                              */
/* ------------------------------------------------------------------------ */

/* Where a level spec goes. */
enum { T_RANGE, T_DEFAULT, T_UNIFIED, T_L2 };

/* Whether c has per-depth caches (levels or a default), which a unified
** cache excludes. */
static int has_depths(const cs_config *c) {
  if (c->deflt.kind != CS_KIND_UNSET) return 1;
  for (int d = 0; d < CS_MAX_LEVELS; d++)
    if (c->level[d].kind != CS_KIND_UNSET) return 1;
  return 0;
}

/* Apply `spec`.  Steps:
**   1. split TARGET:BODY at the first ':' and read the target;
**   2. read the body: one word, or key=value pairs split at ',';
**   3. check that the target fits c (unified against per-depth levels);
**   4. store the level; c is untouched when any step fails. */
cs_status cs_level_apply(cs_config *c, const char *spec, cs_diag *diag) {
  pctx p = {.diag = diag};
  txt_qbuf q;
  cs_status st = CS_OK;
  cs_level_cfg l;
  unsigned lo = 0, hi = 0;
  int target;
  char what[48];
  if (!c || !spec) return cs_fail(diag, CS_E_ARG, "no level spec given");

  /* 1. */
  char *s = strdup(spec);
  if (!s) return cs_fail(diag, CS_E_NOMEM, "out of memory");
  char *colon = strchr(s, ':');
  if (!colon) {
    st = perr(&p, 0, CS_E_SYNTAX, "'%s' is not TARGET:SPEC, as in 4-9:lines=4096,ways=8",
              TXT_Q(q, spec));
    goto done;
  }
  *colon = 0;
  char *body = colon + 1;
  if (!strcmp(s, "default")) target = T_DEFAULT;
  else if (!strcmp(s, "unified")) target = T_UNIFIED;
  else if (!strcmp(s, "l2")) target = T_L2;
  else {
    target = T_RANGE;
    if ((st = read_range(&p, 0, s, &lo, &hi)) != CS_OK) goto done;
  }
  if (target == T_RANGE) {
    if (lo == hi) snprintf(what, sizeof what, "depth %u", lo);
    else snprintf(what, sizeof what, "depths %u-%u", lo, hi);
  } else {
    snprintf(what, sizeof what, "%s", s);
  }

  /* 2. */
  if (!*body) {
    st = perr(&p, 0, CS_E_SYNTAX, "%s: nothing after ':'", what);
    goto done;
  }
  if (!strchr(body, '=')) {
    if ((st = level_word(&p, 0, what, body, &l)) != CS_OK) goto done;
  } else {
    lvb b;
    lvb_init(&b);
    for (char *kv = body, *next; kv; kv = next) {
      next = strchr(kv, ',');
      if (next) *next++ = 0;
      char *eq = strchr(kv, '=');
      if (!*kv) {
        st = perr(&p, 0, CS_E_SYNTAX, "%s: empty key=value pair", what);
        goto done;
      }
      if (!eq) {
        st = perr(&p, 0, CS_E_SYNTAX, "%s: '%s' is not key=value", what, TXT_Q(q, kv));
        goto done;
      }
      *eq = 0;
      if ((st = lvb_key(&p, &b, kv, 0, eq + 1, 0)) != CS_OK) goto done;
    }
    if ((st = lvb_finish(&p, &b, 0, what, &l)) != CS_OK) goto done;
  }

  /* 3. */
  if (target == T_UNIFIED && has_depths(c)) {
    st = perr(&p, 0, CS_E_KEY, "unified: config '%s' has per-depth levels, which a unified "
              "cache excludes", TXT_Q(q, c->name));
    goto done;
  }
  if ((target == T_RANGE || target == T_DEFAULT) && c->unified) {
    st = perr(&p, 0, CS_E_KEY, "%s: config '%s' is unified, which excludes per-depth levels",
              what, TXT_Q(q, c->name));
    goto done;
  }

  /* 4. */
  switch (target) {
  case T_RANGE:
    for (unsigned d = lo; d <= hi; d++) c->level[d] = l;
    break;
  case T_DEFAULT:
    c->deflt = l;
    break;
  case T_UNIFIED:
    c->unified = 1;
    c->unified_cfg = l;
    break;
  case T_L2:
    c->has_l2 = 1;
    c->l2 = l;
    break;
  }
done:
  free(s);
  return st;
}

/* ------------------------------------------------------------------------ */
/* 7. Config files                                                          */
/* ------------------------------------------------------------------------ */

/* The reader of one document. */
typedef struct yp {
  pctx p;                        /* file name and diag */
  yaml_document_t doc;           /* the loaded document */
} yp;

/* A txt_ error as a cs_status: NOMEM, VALUE (a NUL byte) and LIMIT (anchors)
** keep their class, all else (a list or mapping where a single value
** belongs included) is CS_E_SYNTAX; the message gets the "FILE:LINE: "
** prefix, or "FILE: " for line 0.  TXT_OK is CS_OK. */
static cs_status from_txt(const pctx *p, txt_status ts, const txt_err *e) {
  if (ts == TXT_OK) return CS_OK;
  cs_status st = ts == TXT_E_NOMEM   ? CS_E_NOMEM
                 : ts == TXT_E_VALUE ? CS_E_VALUE
                 : ts == TXT_E_LIMIT ? CS_E_LIMIT
                                     : CS_E_SYNTAX;
  if (!e->line) return cs_fail(p->diag, st, "%s: %s", p->file, e->msg);
  return perr(p, e->line, st, "%s", e->msg);
}

/* The text of scalar n, or an error naming `what` (txt_scalar). */
static cs_status scalar(yp *y, const yaml_node_t *n, const char *what, const char **out) {
  txt_err e;
  return from_txt(&y->p, txt_scalar(n, what, out, &e), &e);
}

/* The pairs of mapping n as [*first, *end). */
#define PAIRS(n) (n)->data.mapping.pairs.start, (n)->data.mapping.pairs.top

/* The key of a pair, which must be a scalar (txt_pair_key). */
static cs_status pair_key(yp *y, const yaml_node_pair_t *pr, const yaml_node_t **kn,
                          const yaml_node_t **vn, const char **key) {
  txt_err e;
  return from_txt(&y->p, txt_pair_key(&y->doc, pr, kn, vn, key, &e), &e);
}

/* Read a level value: bypass, infinite, or a mapping of level keys. */
static cs_status level_node(yp *y, const yaml_node_t *n, size_t line, const char *what,
                            cs_level_cfg *out) {
  cs_status st;
  const char *w;
  if (n->type == YAML_SCALAR_NODE) {
    if ((st = scalar(y, n, what, &w)) != CS_OK) return st;
    return level_word(&y->p, txt_node_line(n), what, w, out);
  }
  if (n->type != YAML_MAPPING_NODE)
    return perr(&y->p, txt_node_line(n), CS_E_SYNTAX,
                "%s: expected bypass, infinite or a mapping of keys, found a list", what);
  lvb b;
  lvb_init(&b);
  yaml_node_pair_t *pr, *end;
  for (pr = n->data.mapping.pairs.start, end = n->data.mapping.pairs.top; pr < end; pr++) {
    const yaml_node_t *kn, *vn;
    const char *key, *val;
    if ((st = pair_key(y, pr, &kn, &vn, &key)) != CS_OK) return st;
    if ((st = scalar(y, vn, key, &val)) != CS_OK) return st;
    if ((st = lvb_key(&y->p, &b, key, txt_node_line(kn), val, txt_node_line(vn))) != CS_OK)
      return st;
  }
  return lvb_finish(&y->p, &b, line, what, out);
}

/* The keys of a config. */
enum { C_NAME, C_PRESET, C_DEFAULT, C_LEVELS, C_UNIFIED, C_L2, C_COUNT };
static const char *const config_keys[C_COUNT] = {"name",   "preset",  "default",
                                                 "levels", "unified", "l2"};
#define CONFIG_KEY_LIST "name, preset, default, levels, unified, l2"

/* Read one config from mapping n into c; *name_line gets the line of its
** name.  Steps:
**   1. sort the pairs by key, refusing unknown and repeated keys, so that
**      the keys take effect in a fixed order whatever order they are in;
**   2. name (required, checked);
**   3. preset, the starting point (else an empty config);
**   4. default;
**   5. levels: each key a depth or range, no depth twice;
**   6. unified, which excludes 3, 4 and 5;
**   7. l2;
**   8. the config must define some cache. */
static cs_status load_config(yp *y, const yaml_node_t *n, cs_config *c, size_t *name_line) {
  const yaml_node_t *kn[C_COUNT] = {0}, *vn[C_COUNT] = {0};
  const char *name, *text;
  cs_status st;
  txt_qbuf q;
  int any = 0;

  /* 1. */
  yaml_node_pair_t *pr, *end;
  for (pr = n->data.mapping.pairs.start, end = n->data.mapping.pairs.top; pr < end; pr++) {
    const yaml_node_t *k, *v;
    const char *key;
    int i;
    if ((st = pair_key(y, pr, &k, &v, &key)) != CS_OK) return st;
    for (i = 0; i < C_COUNT && strcmp(key, config_keys[i]); i++) {}
    if (i == C_COUNT)
      return perr(&y->p, txt_node_line(k), CS_E_KEY, "unknown key '%s' in a config (known: "
                  CONFIG_KEY_LIST ")", TXT_Q(q, key));
    if (kn[i])
      return perr(&y->p, txt_node_line(k), CS_E_KEY, "key '%s' given twice (first on line %zu)",
                  key, txt_node_line(kn[i]));
    kn[i] = k;
    vn[i] = v;
  }

  /* 2. */
  if (!vn[C_NAME])
    return perr(&y->p, txt_node_line(n), CS_E_KEY, "config has no name (key 'name')");
  if ((st = scalar(y, vn[C_NAME], "name", &name)) != CS_OK) return st;
  if ((st = check_name(&y->p, txt_node_line(vn[C_NAME]), name)) != CS_OK) return st;
  *name_line = txt_node_line(vn[C_NAME]);

  /* 3. */
  if (vn[C_PRESET]) {
    if ((st = scalar(y, vn[C_PRESET], "preset", &text)) != CS_OK) return st;
    if ((st = preset(&y->p, txt_node_line(vn[C_PRESET]), text, c)) != CS_OK) return st;
    any = 1;
  } else {
    cs_config_init(c, NULL);
  }

  /* 4. */
  if (vn[C_DEFAULT]) {
    if ((st = level_node(y, vn[C_DEFAULT], txt_node_line(kn[C_DEFAULT]), "default", &c->deflt)) !=
        CS_OK)
      return st;
    any = 1;
  }

  /* 5. */
  if (vn[C_LEVELS]) {
    const yaml_node_t *m = vn[C_LEVELS];
    size_t first[CS_MAX_LEVELS] = {0};   /* line where each depth was given */
    if (m->type != YAML_MAPPING_NODE)
      return perr(&y->p, txt_node_line(m), CS_E_SYNTAX,
                  "levels: expected a mapping from depths to caches, as in 4-9: {lines: 4096}");
    for (pr = m->data.mapping.pairs.start, end = m->data.mapping.pairs.top; pr < end; pr++) {
      const yaml_node_t *k, *v;
      const char *key;
      unsigned lo, hi;
      char what[48];
      cs_level_cfg l;
      if ((st = pair_key(y, pr, &k, &v, &key)) != CS_OK) return st;
      if ((st = read_range(&y->p, txt_node_line(k), key, &lo, &hi)) != CS_OK) return st;
      for (unsigned d = lo; d <= hi; d++)
        if (first[d])
          return perr(&y->p, txt_node_line(k), CS_E_KEY, "depth %u given twice (first on line %zu)",
                      d, first[d]);
      for (unsigned d = lo; d <= hi; d++) first[d] = txt_node_line(k);
      if (lo == hi) snprintf(what, sizeof what, "depth %u", lo);
      else snprintf(what, sizeof what, "depths %u-%u", lo, hi);
      if ((st = level_node(y, v, txt_node_line(k), what, &l)) != CS_OK) return st;
      for (unsigned d = lo; d <= hi; d++) c->level[d] = l;
      any = 1;
    }
  }

  /* 6. */
  if (vn[C_UNIFIED]) {
    for (int i = C_PRESET; i <= C_LEVELS; i++)
      if (kn[i])
        return perr(&y->p, txt_node_line(kn[C_UNIFIED]), CS_E_KEY,
                    "unified excludes preset, default and levels ('%s' on line %zu)",
                    config_keys[i], txt_node_line(kn[i]));
    if ((st = level_node(y, vn[C_UNIFIED], txt_node_line(kn[C_UNIFIED]), "unified",
                         &c->unified_cfg)) != CS_OK)
      return st;
    c->unified = 1;
    any = 1;
  }

  /* 7. */
  if (vn[C_L2]) {
    if ((st = level_node(y, vn[C_L2], txt_node_line(kn[C_L2]), "l2", &c->l2)) != CS_OK) return st;
    c->has_l2 = 1;
  }

  /* 8. */
  if (!any)
    return perr(&y->p, txt_node_line(n), CS_E_KEY,
                "config '%s' defines no cache (give preset, default, levels or unified)", name);
  snprintf(c->name, sizeof c->name, "%s", name);
  return CS_OK;
}

/* A config's name and place, for the duplicate check. */
typedef struct nref {
  const char *name;              /* the config's name */
  size_t idx;                    /* its index in the file */
  size_t line;                   /* the line of its name */
} nref;

static int nref_cmp(const void *a, const void *b) {
  const nref *x = a, *y = b;
  int r = strcmp(x->name, y->name);
  if (r) return r;
  return x->idx < y->idx ? -1 : x->idx > y->idx;
}

/* Refuse two configs of one name.  Sorting by (name, index) puts each
** name's first use just before its first repeat; of all repeats, the one
** earliest in the file is reported. */
static cs_status check_duplicates(yp *y, const cs_config *c, const size_t *lines, size_t n) {
  if (n < 2) return CS_OK;
  nref *r = malloc(n * sizeof *r);
  if (!r) return cs_fail(y->p.diag, CS_E_NOMEM, "%s: out of memory", y->p.file);
  for (size_t i = 0; i < n; i++) r[i] = (nref){c[i].name, i, lines[i]};
  qsort(r, n, sizeof *r, nref_cmp);
  size_t best = n;
  for (size_t i = 1; i < n; i++)
    if (!strcmp(r[i].name, r[i - 1].name) && (best == n || r[i].idx < r[best].idx)) best = i;
  cs_status st = CS_OK;
  if (best < n)
    st = perr(&y->p, r[best].line, CS_E_KEY, "duplicate config name '%s' (first on line %zu)",
              r[best].name, r[best - 1].line);
  free(r);
  return st;
}

/* Read the document's configs.  Steps:
**   1. the root must be a mapping: either `configs:` and nothing else, a
**      non-empty list of config mappings, or one config mapping;
**   2. a node may appear in the list only once (an alias repeated is a
**      repeated name, refused before the configs are allocated);
**   3. read every config, then refuse duplicate names. */
static cs_status load_document(yp *y, cs_config **out, size_t *n) {
  yaml_node_t *root = yaml_document_get_root_node(&y->doc);
  const yaml_node_t *list = NULL, *single = NULL;
  cs_config *c = NULL;
  size_t *lines = NULL, count, i;
  unsigned char *used = NULL;
  cs_status st = CS_OK;
  txt_qbuf q;

  /* 1. */
  if (!root)
    return perr(&y->p, 1, CS_E_SYNTAX, "empty document (expected a config, or configs: [...])");
  if (root->type != YAML_MAPPING_NODE)
    return perr(&y->p, txt_node_line(root), CS_E_SYNTAX,
                "expected a mapping (a config, or configs: [...]), found a %s",
                txt_kind_name(root));
  yaml_node_pair_t *pr, *end;
  const yaml_node_t *configs_key = NULL;
  for (pr = root->data.mapping.pairs.start, end = root->data.mapping.pairs.top; pr < end; pr++) {
    const yaml_node_t *k, *v;
    const char *key;
    if ((st = pair_key(y, pr, &k, &v, &key)) != CS_OK) return st;
    if (strcmp(key, "configs")) continue;
    if (configs_key)
      return perr(&y->p, txt_node_line(k), CS_E_KEY,
                  "key 'configs' given twice (first on line %zu)", txt_node_line(configs_key));
    configs_key = k;
    list = v;
  }
  if (list) {
    for (pr = root->data.mapping.pairs.start; pr < end; pr++) {
      const yaml_node_t *k = yaml_document_get_node(&y->doc, pr->key);
      const char *key = (const char *)k->data.scalar.value;
      if (strcmp(key, "configs"))
        return perr(&y->p, txt_node_line(k), CS_E_KEY,
                    "unknown key '%s' next to 'configs' (a file holds configs: [...] or one "
                    "config)", TXT_Q(q, key));
    }
    if (list->type != YAML_SEQUENCE_NODE)
      return perr(&y->p, txt_node_line(list), CS_E_SYNTAX, "configs: expected a list of configs");
    count = (size_t)(list->data.sequence.items.top - list->data.sequence.items.start);
    if (!count) return perr(&y->p, txt_node_line(list), CS_E_VALUE, "configs: empty list");
  } else {
    single = root;
    count = 1;
  }

  /* 2. */
  if (list) {
    size_t nodes = (size_t)(y->doc.nodes.top - y->doc.nodes.start);
    used = calloc(nodes + 1, 1);
    if (!used) return perr(&y->p, 1, CS_E_NOMEM, "out of memory");
    for (i = 0; i < count; i++) {
      int id = list->data.sequence.items.start[i];
      const yaml_node_t *it = yaml_document_get_node(&y->doc, id);
      if (!it || it->type != YAML_MAPPING_NODE) {
        st = perr(&y->p, it ? txt_node_line(it) : txt_node_line(list), CS_E_SYNTAX,
                  "configs: item %zu is not a config mapping", i + 1);
        goto fail;
      }
      if (used[id]) {
        st = perr(&y->p, txt_node_line(list), CS_E_KEY,
                  "configs: item %zu repeats the config of line %zu (an alias)", i + 1,
                  txt_node_line(it));
        goto fail;
      }
      used[id] = 1;
    }
  }

  /* 3. */
  c = malloc(count * sizeof *c);
  lines = malloc(count * sizeof *lines);
  if (!c || !lines) {
    st = perr(&y->p, 1, CS_E_NOMEM, "out of memory (%zu configs)", count);
    goto fail;
  }
  for (i = 0; i < count; i++) {
    const yaml_node_t *it =
        single ? single : yaml_document_get_node(&y->doc, list->data.sequence.items.start[i]);
    if ((st = load_config(y, it, &c[i], &lines[i])) != CS_OK) goto fail;
  }
  if ((st = check_duplicates(y, c, lines, count)) != CS_OK) goto fail;
  free(used);
  free(lines);
  *out = c;
  *n = count;
  return CS_OK;
fail:
  free(used);
  free(lines);
  free(c);
  return st;
}

/* What a config file may hold of YAML (txt_yaml_load). */
static const txt_yaml_rules config_rules = {
  .max_nesting = CS_CONFIG_MAX_NESTING,
  .max_anchors = CS_CONFIG_MAX_ANCHORS,
  .nest_note = "a config file nests 5",
  .second_note = "a file holds one; list configs under configs:",
};

/* Parse text.  Steps:
**   1. load its one YAML document (txt_yaml_load: nesting and anchors
**      checked on the event stream, syntax errors named by line, a second
**      document refused);
**   2. read the configs (load_document). */
cs_status cs_config_parse(const char *text, size_t len, const char *name, cs_config **out,
                          size_t *n, cs_diag *diag) {
  yp y;
  txt_err e;
  cs_status st;
  if (out) *out = NULL;
  if (n) *n = 0;
  if (!out || !n || (!text && len)) return cs_fail(diag, CS_E_ARG, "no text or output given");
  if (!text) text = "";
  memset(&y, 0, sizeof y);
  y.p.diag = diag;
  y.p.has_file = 1;
  txt_clean(y.p.file, name ? name : "<config>", sizeof y.p.file - 4);

  /* 1. */
  if ((st = from_txt(&y.p, txt_yaml_load(text, len, &config_rules, &y.doc, &e), &e)) != CS_OK)
    return st;

  /* 2. */
  st = load_document(&y, out, n);
  yaml_document_delete(&y.doc);
  return st;
}

cs_status cs_config_load(const char *path, cs_config **out, size_t *n, cs_diag *diag) {
  char eb[128], pb[200];
  if (out) *out = NULL;
  if (n) *n = 0;
  if (!path || !out || !n) return cs_fail(diag, CS_E_ARG, "no path or output given");
  txt_clean(pb, path, sizeof pb - 4);
  char *buf;
  size_t len;
  fmt_error fe;
  memset(&fe, 0, sizeof fe);
  switch (fmt_read_file(path, CS_CONFIG_MAX_BYTES, &buf, &len, &fe)) {
  case FMT_OK: break;
  case FMT_E_NOMEM: return cs_fail(diag, CS_E_NOMEM, "%s: out of memory", pb);
  case FMT_E_LIMIT:
    return cs_fail(diag, CS_E_LIMIT, "%s: larger than the %zu MiB a config file may be", pb,
                   (size_t)CS_CONFIG_MAX_BYTES >> 20);
  default:
    return cs_fail(diag, CS_E_IO, "%s: cannot %s: %s", pb, fe.what,
                   strerror_r(fe.sys_errno, eb, sizeof eb));
  }
  cs_status st = cs_config_parse(buf, len, path, out, n, diag);
  free(buf);
  return st;
}
