/*
** fuzz_spec.c: libFuzzer target for the sweep file reader
** (sweeps/spec.c, format in sweeps/sweep.md).
**
** Every input goes to sw_spec_parse as a sweep file.  Rejecting it is the
** normal outcome.  What must never happen is a crash, a leak, a hang or a
** sanitizer report; and the reader must keep its promises, checked here:
**   a. a failure fills the diag with the returned status and one line
**      starting with the file's name and a line number, and hands out no
**      spec;
**   b. what it accepts is sound: a valid name, every factor with at least
**      one level and no level twice, cameras with finite poses, overrides
**      that cachesim's compact form takes, constraints between known
**      factors and integers;
**   c. normalization is a fixed point: the spec written back as JSON by
**      the writer here (normalized levels, cameras at full precision, the
**      overrides as mappings) reads back as the same spec.
** The seed corpus (corpus/spec) holds good and bad sweep files.  replay.c
** runs the same function over the committed corpus under ctest.
*/
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cs.h"
#include "sw.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* a. */
static void check_failure(sw_status st, const sw_diag *d) {
  if (st == SW_OK || d->status != st || !d->msg[0] || strchr(d->msg, '\n') ||
      strnlen(d->msg, sizeof d->msg) >= sizeof d->msg)
    abort();
  if (st != SW_E_NOMEM && strncmp(d->msg, "fuzz.yaml:", 10)) abort();
}

static int known_factor(const char *s) {
  for (int i = 0; i < SW_T_NTRACE; i++)
    if (!strcmp(s, sw_trace_factor_name(i))) return 1;
  for (int i = 0; i < SW_C_NCACHE; i++)
    if (!strcmp(s, sw_cache_factor_name(i))) return 1;
  return 0;
}

static int is_uint(const char *s) {
  if (!*s) return 0;
  for (; *s; s++)
    if (*s < '0' || *s > '9') return 0;
  return 1;
}

static void check_factor(const sw_factor *f) {
  if (!f->v || f->n < 1) abort();
  for (size_t i = 0; i < f->n; i++) {
    if (!f->v[i] || !f->v[i][0]) abort();
    for (size_t j = 0; j < i; j++)
      if (!strcmp(f->v[i], f->v[j])) abort();
  }
}

/* b. */
static void check_spec(const sw_spec *s) {
  size_t n = strnlen(s->name, sizeof s->name);
  if (n < 1 || n > SW_NAME_MAX) abort();
  for (int i = 0; i < SW_T_NTRACE; i++) check_factor(&s->trace[i]);
  for (int i = 0; i < SW_C_NCACHE; i++) check_factor(&s->cache[i]);
  if (!s->camera || s->ncamera < 1) abort();
  for (size_t i = 0; i < s->ncamera; i++) {
    const sw_camera *c = &s->camera[i];
    if (!c->name[0]) abort();
    for (size_t j = 0; j < i; j++)
      if (!strcmp(c->name, s->camera[j].name)) abort();
    if (c->is_default) continue;
    for (int k = 0; k < 3; k++)
      if (c->eye[k] != c->eye[k] || c->target[k] != c->target[k] || c->up[k] != c->up[k]) abort();
    if (!(c->fov > 0) || (!c->ortho && !(c->fov < 180))) abort();
  }
  for (size_t i = 0; i < s->noverride; i++) {
    cs_config c;
    cs_diag d;
    cs_config_init(&c, "f");
    if (cs_level_apply(&c, s->override_spec[i], &d) != CS_OK) abort();
  }
  for (size_t i = 0; i < s->nresponses; i++)
    if (!s->responses[i] || !s->responses[i][0]) abort();
  for (size_t i = 0; i < s->nconstraints; i++) {
    const sw_constraint *k = &s->constraints[i];
    if (!(known_factor(k->lhs) || is_uint(k->lhs)) || !(known_factor(k->rhs) || is_uint(k->rhs)))
      abort();
    if (is_uint(k->lhs) && is_uint(k->rhs)) abort();
  }
}

/* c.  The writer: a growing buffer and JSON strings. */
typedef struct wb { char *s; size_t n, cap; } wb;

static void put(wb *b, const char *t, size_t n) {
  if (b->n + n + 1 > b->cap) {
    b->cap = (b->n + n + 1) * 2;
    b->s = realloc(b->s, b->cap);
    if (!b->s) abort();
  }
  memcpy(b->s + b->n, t, n);
  b->n += n;
  b->s[b->n] = 0;
}
static void puts_(wb *b, const char *t) { put(b, t, strlen(t)); }

static void put_str(wb *b, const char *t, size_t n) {
  char esc[8];
  puts_(b, "\"");
  for (size_t i = 0; i < n; i++) {
    unsigned char ch = (unsigned char)t[i];
    if (ch == '"' || ch == '\\') {
      esc[0] = '\\';
      esc[1] = (char)ch;
      put(b, esc, 2);
    } else if (ch < 0x20 || ch == 0x7f) {
      snprintf(esc, sizeof esc, "\\u%04x", ch);
      puts_(b, esc);
    } else if (ch >= 0x80) {
      /* libyaml hands out valid UTF-8; every code point beyond ASCII is
      ** escaped, since YAML folds some (NEL, LS, PS) in quoted text */
      int extra = ch >= 0xf0 ? 3 : ch >= 0xe0 ? 2 : 1;
      uint32_t cp = ch & (0x3fu >> extra);
      for (int k = 0; k < extra && i + 1 < n; k++) cp = cp << 6 | ((unsigned char)t[++i] & 0x3f);
      char u[16];
      snprintf(u, sizeof u, "\\U%08x", (unsigned)cp);
      puts_(b, u);
    } else {
      put(b, (const char *)&t[i], 1);
    }
  }
  puts_(b, "\"");
}
static void put_cstr(wb *b, const char *t) { put_str(b, t, strlen(t)); }

static void put_factor(wb *b, const char *name, const sw_factor *f, int *first) {
  if (!*first) puts_(b, ", ");
  *first = 0;
  put_cstr(b, name);
  puts_(b, ": [");
  for (size_t i = 0; i < f->n; i++) {
    if (i) puts_(b, ", ");
    put_cstr(b, f->v[i]);
  }
  puts_(b, "]");
}

static void put_vec(wb *b, const char *key, const double v[3]) {
  char t[128];
  snprintf(t, sizeof t, ", \"%s\": [%.17g, %.17g, %.17g]", key, v[0], v[1], v[2]);
  puts_(b, t);
}

/* An override "R:BODY" as the pair "R": BODY, BODY a word or a mapping. */
static void put_override(wb *b, const char *spec) {
  const char *colon = strchr(spec, ':');
  if (!colon) abort();
  put_str(b, spec, (size_t)(colon - spec));
  puts_(b, ": ");
  const char *body = colon + 1;
  if (!strchr(body, '=')) {
    put_cstr(b, body);
    return;
  }
  puts_(b, "{");
  for (const char *p = body; *p;) {
    const char *eq = strchr(p, '='), *end = strchr(p, ',');
    if (!end) end = p + strlen(p);
    if (!eq || eq > end) abort();
    if (p != body) puts_(b, ", ");
    put_str(b, p, (size_t)(eq - p));
    puts_(b, ": ");
    put_str(b, eq + 1, (size_t)(end - eq - 1));
    p = *end ? end + 1 : end;
  }
  puts_(b, "}");
}

static char *write_spec(const sw_spec *s, size_t *len) {
  wb b = {0};
  char t[64];
  int first = 1;
  puts_(&b, "{\"name\": ");
  put_cstr(&b, s->name);
  puts_(&b, ",\n \"trace\": {");
  for (int i = 0; i < SW_T_NTRACE; i++) put_factor(&b, sw_trace_factor_name(i), &s->trace[i], &first);
  puts_(&b, ",\n  \"camera\": [");
  for (size_t i = 0; i < s->ncamera; i++) {
    const sw_camera *c = &s->camera[i];
    if (i) puts_(&b, ", ");
    if (c->is_default) { puts_(&b, "\"default\""); continue; }
    puts_(&b, "{\"name\": ");
    put_cstr(&b, c->name);
    put_vec(&b, "eye", c->eye);
    put_vec(&b, "target", c->target);
    put_vec(&b, "up", c->up);
    snprintf(t, sizeof t, ", \"%s\": %.17g}", c->ortho ? "ortho" : "fov", c->fov);
    puts_(&b, t);
  }
  puts_(&b, s->solid ? "], \"solid\": true},\n" : "], \"solid\": false},\n");
  puts_(&b, " \"cache\": {");
  first = 1;
  for (int i = 0; i < SW_C_NCACHE; i++) put_factor(&b, sw_cache_factor_name(i), &s->cache[i], &first);
  if (s->noverride) {
    puts_(&b, ", \"levels\": {");
    for (size_t i = 0; i < s->noverride; i++) {
      if (i) puts_(&b, ", ");
      put_override(&b, s->override_spec[i]);
    }
    puts_(&b, "}");
  }
  puts_(&b, "}");
  if (s->nresponses) {
    puts_(&b, ",\n \"responses\": [");
    for (size_t i = 0; i < s->nresponses; i++) {
      if (i) puts_(&b, ", ");
      put_cstr(&b, s->responses[i]);
    }
    puts_(&b, "]");
  }
  if (s->nconstraints) {
    puts_(&b, ",\n \"constraints\": [");
    for (size_t i = 0; i < s->nconstraints; i++) {
      if (i) puts_(&b, ", ");
      put_cstr(&b, s->constraints[i].text);
    }
    puts_(&b, "]");
  }
  puts_(&b, "}\n");
  *len = b.n;
  return b.s;
}

static int factor_eq(const sw_factor *a, const sw_factor *b) {
  if (a->n != b->n) return 0;
  for (size_t i = 0; i < a->n; i++)
    if (strcmp(a->v[i], b->v[i])) return 0;
  return 1;
}

static void check_same(const sw_spec *a, const sw_spec *b) {
  if (strcmp(a->name, b->name) || a->solid != b->solid) abort();
  for (int i = 0; i < SW_T_NTRACE; i++)
    if (!factor_eq(&a->trace[i], &b->trace[i])) abort();
  for (int i = 0; i < SW_C_NCACHE; i++)
    if (!factor_eq(&a->cache[i], &b->cache[i])) abort();
  if (a->ncamera != b->ncamera || a->noverride != b->noverride ||
      a->nresponses != b->nresponses || a->nconstraints != b->nconstraints)
    abort();
  for (size_t i = 0; i < a->ncamera; i++) {
    const sw_camera *x = &a->camera[i], *y = &b->camera[i];
    if (strcmp(x->name, y->name) || x->is_default != y->is_default || x->ortho != y->ortho ||
        x->fov != y->fov)
      abort();
    for (int k = 0; k < 3; k++)
      if (x->eye[k] != y->eye[k] || x->target[k] != y->target[k] || x->up[k] != y->up[k])
        abort();
  }
  for (size_t i = 0; i < a->noverride; i++)
    if (strcmp(a->override_spec[i], b->override_spec[i])) abort();
  for (size_t i = 0; i < a->nresponses; i++)
    if (strcmp(a->responses[i], b->responses[i])) abort();
  for (size_t i = 0; i < a->nconstraints; i++) {
    const sw_constraint *x = &a->constraints[i], *y = &b->constraints[i];
    if (strcmp(x->lhs, y->lhs) || strcmp(x->op, y->op) || strcmp(x->rhs, y->rhs) ||
        strcmp(x->text, y->text))
      abort();
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  sw_spec *s = (sw_spec *)&s, *t = NULL;
  sw_diag d;
  memset(&d, 0, sizeof d);
  sw_status st = sw_spec_parse((const char *)data, size, "fuzz.yaml", &s, &d);
  if (st != SW_OK) {
    if (s) abort();
    check_failure(st, &d);
    return 0;
  }
  if (!s) abort();
  check_spec(s);
  size_t len;
  char *text = write_spec(s, &len);
  memset(&d, 0, sizeof d);
  if (sw_spec_parse(text, len, "fuzz.yaml", &t, &d) != SW_OK) {
    fprintf(stderr, "round trip failed: %s\n--- written:\n%s---\n", d.msg, text);
    abort();
  }
  check_same(s, t);
  free(text);
  sw_spec_free(t);
  sw_spec_free(s);
  return 0;
}
