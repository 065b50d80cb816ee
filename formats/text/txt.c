/*
** txt.c: the helpers under octrace's YAML readers (txt.h).
**
** cachesim's config reader and the sweep file reader began as two copies
** of the same scalar readers and libyaml plumbing; this file is the one
** copy they now share.  It knows nothing of either format: it reads
** integers, names and depth ranges, quotes user text for messages, and
** loads one YAML document with the limits and notes its caller gives.
** Errors come back as a txt_status and a txt_err (line and one line of
** text, no prefix); the readers turn them into their own statuses, so the
** class of an error stays each format's decision (a list where a value
** belongs is a syntax error in a config file, an invalid value in a sweep
** file).  The layout:
**
**   1. Status codes and the error helper.
**   2. Scalar text: txt_clean, integers, names, depth ranges.
**   3. libyaml: errors, the event-stream check, the loader, accessors.
*/
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmt.h"
#include "txt.h"

/* ------------------------------------------------------------------------ */
/* 1. Status codes                                                          */
/* ------------------------------------------------------------------------ */

const char *txt_strerror(txt_status s) {
  switch (s) {
  case TXT_OK:       return "success";
  case TXT_E_NOMEM:  return "out of memory";
  case TXT_E_SYNTAX: return "syntax error";
  case TXT_E_SHAPE:  return "a list or mapping where a single value belongs";
  case TXT_E_VALUE:  return "invalid value";
  case TXT_E_LIMIT:  return "beyond a limit";
  }
  return "unknown error";
}

/* Fill err (which may be NULL) and return st. */
static txt_status fail(txt_err *err, txt_status st, size_t line, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static txt_status fail(txt_err *err, txt_status st, size_t line, const char *fmt, ...) {
  if (err) {
    va_list ap;
    va_start(ap, fmt);
    fmt_vline(err->msg, sizeof err->msg, fmt, ap);
    va_end(ap);
    err->line = line;
  }
  return st;
}

/* ------------------------------------------------------------------------ */
/* 2. Scalar text                                                           */
/* ------------------------------------------------------------------------ */

const char *txt_clean(char *dst, const char *s, size_t max) {
  size_t i = 0;
  for (; i < max && s[i]; i++) {
    unsigned char ch = (unsigned char)s[i];
    dst[i] = (ch < 0x20 || ch == 0x7f) ? '?' : (char)ch;
  }
  if (s[i]) { memcpy(dst + i, "...", 3); i += 3; }
  dst[i] = 0;
  return dst;
}

/* Steps: 1. at least one digit; 2. digits, noting overflow but reading
** on, so that "99999999999999999999x" is a bad form, not an overflow;
** 3. the suffix; 4. nothing after it; 5. the product must fit. */
int txt_read_uint_n(const char *s, size_t n, int suffix, uint64_t *v) {
  const char *p = s, *e = s + n;
  uint64_t x = 0, mul = 1;
  int ovf = 0;
  /* 1. */
  if (p == e || *p < '0' || *p > '9') return 0;
  /* 2. */
  for (; p < e && *p >= '0' && *p <= '9'; p++) {
    unsigned dg = (unsigned)(*p - '0');
    if (x > (UINT64_MAX - dg) / 10) ovf = 1;
    else x = x * 10 + dg;
  }
  /* 3. */
  if (suffix && p < e && (*p == 'k' || *p == 'K')) { mul = 1024; p++; }
  else if (suffix && p < e && *p == 'M') { mul = 1048576; p++; }
  /* 4. */
  if (p != e) return 0;
  /* 5. */
  if (ovf || x > UINT64_MAX / mul) return 2;
  *v = x * mul;
  return 1;
}

int txt_read_uint(const char *s, int suffix, uint64_t *v) {
  return txt_read_uint_n(s, strlen(s), suffix, v);
}

int txt_name_ok(const char *s, size_t max) {
  size_t n = strlen(s);
  if (n < 1 || n > max) return 0;
  for (size_t i = 0; i < n; i++) {
    unsigned char ch = (unsigned char)s[i];
    if (!((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
          ch == '_' || ch == '.' || ch == ':' || ch == '+' || ch == '-'))
      return 0;
  }
  return 1;
}

/* Steps: 1. split at the first '-' and read both sides (D alone is D-D);
** 2. either side not digits: TXT_RANGE_FORM; 3. either side beyond 64
** bits or not below limit: TXT_RANGE_BIG; 4. E < D: TXT_RANGE_BACKWARD. */
txt_range txt_read_range(const char *s, unsigned limit, unsigned *lo, unsigned *hi,
                         const char **bad, size_t *bad_len) {
  /* 1. */
  const char *dash = strchr(s, '-');
  size_t n = dash ? (size_t)(dash - s) : strlen(s);
  uint64_t a = 0, b = 0;
  int ra = txt_read_uint_n(s, n, 0, &a);
  int rb = dash ? txt_read_uint(dash + 1, 0, &b) : ra;
  if (!dash) b = a;
  /* 2. */
  if (!ra || !rb) return TXT_RANGE_FORM;
  /* 3. */
  int a_bad = ra == 2 || a >= limit;
  if (a_bad || rb == 2 || b >= limit) {
    if (bad) *bad = a_bad ? s : dash + 1;
    if (bad_len) *bad_len = a_bad ? n : strlen(dash + 1);
    return TXT_RANGE_BIG;
  }
  /* 4. */
  if (b < a) return TXT_RANGE_BACKWARD;
  *lo = (unsigned)a;
  *hi = (unsigned)b;
  return TXT_RANGE_OK;
}

/* ------------------------------------------------------------------------ */
/* 3. libyaml                                                               */
/* ------------------------------------------------------------------------ */

size_t txt_node_line(const yaml_node_t *n) { return n->start_mark.line + 1; }

const char *txt_kind_name(const yaml_node_t *n) {
  return n->type == YAML_MAPPING_NODE ? "mapping" : n->type == YAML_SEQUENCE_NODE ? "list"
                                                                                   : "single value";
}

/* The line of byte `off` of text. */
static size_t offset_line(const char *text, size_t len, size_t off) {
  size_t line = 1;
  for (size_t i = 0; i < off && i < len; i++) line += text[i] == '\n';
  return line;
}

/* A reader error (bad UTF-8, a control byte) has an offset, not a mark;
** the others have the mark of the problem and perhaps of its context. */
txt_status txt_yaml_error(const yaml_parser_t *ps, const char *text, size_t len, txt_err *err) {
  const char *problem = ps->problem ? ps->problem : "malformed input";
  size_t line;
  if (ps->error == YAML_MEMORY_ERROR) return fail(err, TXT_E_NOMEM, 1, "out of memory");
  if (ps->error == YAML_READER_ERROR) {
    line = offset_line(text, len, ps->problem_offset);
    return fail(err, TXT_E_SYNTAX, line, "syntax error: %s", problem);
  }
  line = ps->problem_mark.line + 1;
  if (ps->context)
    return fail(err, TXT_E_SYNTAX, line, "syntax error: %s (%s on line %zu)", problem,
                ps->context, ps->context_mark.line + 1);
  return fail(err, TXT_E_SYNTAX, line, "syntax error: %s", problem);
}

/* Check the nesting and the anchors of text on libyaml's event stream
** against rules.  A syntax error found here is reported as the loader
** would report it. */
static txt_status check_events(const char *text, size_t len, const txt_yaml_rules *rules,
                               txt_err *err) {
  yaml_parser_t ps;
  yaml_event_t ev;
  txt_status st = TXT_OK;
  int depth = 0;
  size_t anchors = 0;
  if (!yaml_parser_initialize(&ps)) return fail(err, TXT_E_NOMEM, 1, "out of memory");
  yaml_parser_set_input_string(&ps, (const unsigned char *)text, len);
  for (;;) {
    if (!yaml_parser_parse(&ps, &ev)) {
      st = txt_yaml_error(&ps, text, len, err);
      break;
    }
    yaml_event_type_t type = ev.type;
    const yaml_char_t *anchor = type == YAML_SCALAR_EVENT           ? ev.data.scalar.anchor
                                : type == YAML_SEQUENCE_START_EVENT ? ev.data.sequence_start.anchor
                                : type == YAML_MAPPING_START_EVENT  ? ev.data.mapping_start.anchor
                                                                    : NULL;
    if (type == YAML_SEQUENCE_START_EVENT || type == YAML_MAPPING_START_EVENT) {
      if (++depth > rules->max_nesting)
        st = fail(err, TXT_E_SYNTAX, ev.start_mark.line + 1,
                  "lists and mappings nested more than %d deep (%s)", rules->max_nesting,
                  rules->nest_note);
    } else if (type == YAML_SEQUENCE_END_EVENT || type == YAML_MAPPING_END_EVENT) {
      depth--;
    }
    if (anchor && ++anchors > rules->max_anchors)
      st = fail(err, TXT_E_LIMIT, ev.start_mark.line + 1, "more than %zu anchors (&name)",
                rules->max_anchors);
    yaml_event_delete(&ev);
    if (st != TXT_OK || type == YAML_STREAM_END_EVENT) break;
  }
  yaml_parser_delete(&ps);
  return st;
}

/* The steps are in txt.h; step 3 loads on, and a document with a root
** node there is a second document. */
txt_status txt_yaml_load(const char *text, size_t len, const txt_yaml_rules *rules,
                         yaml_document_t *doc, txt_err *err) {
  yaml_parser_t ps;
  yaml_document_t more;
  txt_status st;
  /* 1. */
  if ((st = check_events(text, len, rules, err)) != TXT_OK) return st;
  if (!yaml_parser_initialize(&ps)) return fail(err, TXT_E_NOMEM, 0, "out of memory");
  yaml_parser_set_input_string(&ps, (const unsigned char *)text, len);

  /* 2. */
  if (!yaml_parser_load(&ps, doc)) {
    st = txt_yaml_error(&ps, text, len, err);
    yaml_parser_delete(&ps);
    return st;
  }

  /* 3. */
  if (!yaml_parser_load(&ps, &more)) {
    st = txt_yaml_error(&ps, text, len, err);
  } else {
    yaml_node_t *extra = yaml_document_get_root_node(&more);
    if (extra)
      st = fail(err, TXT_E_SYNTAX, txt_node_line(extra), "a second YAML document (%s)",
                rules->second_note);
    yaml_document_delete(&more);
  }
  yaml_parser_delete(&ps);
  if (st != TXT_OK) yaml_document_delete(doc);
  return st;
}

txt_status txt_scalar(const yaml_node_t *n, const char *what, const char **out, txt_err *err) {
  *out = "";
  if (n->type != YAML_SCALAR_NODE)
    return fail(err, TXT_E_SHAPE, txt_node_line(n), "%s: expected a single value, found a %s",
                what, txt_kind_name(n));
  const char *s = (const char *)n->data.scalar.value;
  if (strlen(s) != n->data.scalar.length)
    return fail(err, TXT_E_VALUE, txt_node_line(n), "%s: value holds a NUL byte", what);
  *out = s;
  return TXT_OK;
}

/* A pair whose nodes the document does not hold cannot come from
** libyaml's loader; it is reported on line 1 all the same. */
txt_status txt_pair_key(yaml_document_t *doc, const yaml_node_pair_t *pr,
                        const yaml_node_t **kn, const yaml_node_t **vn, const char **key,
                        txt_err *err) {
  *key = "";
  *kn = yaml_document_get_node(doc, pr->key);
  *vn = yaml_document_get_node(doc, pr->value);
  if (!*kn || !*vn) return fail(err, TXT_E_SYNTAX, 1, "broken mapping");
  return txt_scalar(*kn, "key", key, err);
}
