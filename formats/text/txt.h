/*
** txt.h: the public interface of octrace's text-format helpers (prefix
** txt_).
**
** Two readers take YAML files written by people: cachesim's config reader
** (cachesim/config.c) and the sweep file reader (sweeps/spec.c).  They
** read different formats into different structs and report errors in
** their own status codes, but the pieces under the format are the same,
** and this module holds them once:
**
**   1. Status codes and errors.  A txt_ call that can fail returns a
**      txt_status and fills a txt_err with the 1-based line at fault and
**      one line of text without a "FILE:LINE: " prefix.  Each reader maps
**      the status to its own (cs_status, sw_status) and adds the prefix,
**      so that every error stays the reader's own.
**   2. Scalar text: quoting of user text in messages (cut short, stripped
**      of control bytes), integers with k/M suffixes, names, depth ranges.
**   3. libyaml: loading one document safely (nesting and anchors checked
**      on the event stream first, a second document refused), libyaml's
**      errors as txt_err, and small accessors over the loaded tree.
**
** Nothing here prints, exits or keeps state; every call is reentrant.
*/
#ifndef OCTRACE_TXT_H
#define OCTRACE_TXT_H

#include <stddef.h>
#include <stdint.h>
#include <yaml.h>

/* ------------------------------------------------------------------------ */
/* 1. Status codes and errors                                               */
/* ------------------------------------------------------------------------ */

typedef enum txt_status {
  TXT_OK = 0,
  TXT_E_NOMEM,                   /* out of memory (libyaml's or ours) */
  TXT_E_SYNTAX,                  /* not YAML, nested too deep, a second document,
                                    a broken mapping */
  TXT_E_SHAPE,                   /* a list or mapping where a single value belongs */
  TXT_E_VALUE,                   /* a single value holding a NUL byte */
  TXT_E_LIMIT                    /* more anchors than the caller allows */
} txt_status;

const char *txt_strerror(txt_status s);

/* Longest message of a txt_err, with its NUL, in bytes.  512: at least the
** largest diag of a reader (sw_diag's 512; cs_diag holds 320), so that a
** reader that formats the message into its own diag cuts it exactly where
** formatting it there directly would have. */
#define TXT_MSG_MAX 512

typedef struct txt_err {
  size_t line;                   /* 1-based line at fault; 0: the whole file */
  char msg[TXT_MSG_MAX];         /* one line, no "FILE:LINE: " prefix */
} txt_err;

/* ------------------------------------------------------------------------ */
/* 2. Scalar text                                                           */
/* ------------------------------------------------------------------------ */

/* Longest piece of user text quoted in a message, in bytes.  Default 40:
** enough to recognize a value, short enough that a message quoting two
** values and a path stays within cs_diag's 320 bytes. */
#define TXT_QUOTE_MAX 40

/* Copy at most `max` bytes of s into dst (which holds max + 4 bytes),
** control bytes replaced by '?', "..." appended when s was longer.
** Returns dst. */
const char *txt_clean(char *dst, const char *s, size_t max);

/* A quoting buffer; a message that quotes two values uses two.
** TXT_Q(b, s) is s cleaned into b, cut at TXT_QUOTE_MAX bytes. */
typedef struct txt_qbuf { char text[TXT_QUOTE_MAX + 4]; } txt_qbuf;
#define TXT_Q(b, str) txt_clean((b).text, (str), TXT_QUOTE_MAX)

/* Read the n bytes at s as decimal digits, then (when `suffix`) an
** optional k or K (x 1024) or M (x 1048576).  Returns 0 if they are not of
** that form, 2 if they are but the value does not fit in 64 bits, else 1
** with *v set.  txt_read_uint reads the whole string s. */
int txt_read_uint_n(const char *s, size_t n, int suffix, uint64_t *v);
int txt_read_uint(const char *s, int suffix, uint64_t *v);

/* Is s a name: 1..max bytes of [A-Za-z0-9_.:+-]? */
int txt_name_ok(const char *s, size_t max);

/* What txt_read_range found. */
typedef enum txt_range {
  TXT_RANGE_OK,                  /* *lo, *hi set */
  TXT_RANGE_FORM,                /* not a depth D or a range D-E */
  TXT_RANGE_BIG,                 /* a depth not below `limit` (or beyond 64 bits) */
  TXT_RANGE_BACKWARD             /* a range D-E with E < D */
} txt_range;

/* Read a depth D or a range D-E of decimal depths, each below `limit`,
** into [*lo, *hi] (left alone unless TXT_RANGE_OK).  On TXT_RANGE_BIG,
** *bad and *bad_len (when not NULL) name the bytes of s of the depth at
** fault, the first one when both are. */
txt_range txt_read_range(const char *s, unsigned limit, unsigned *lo, unsigned *hi,
                         const char **bad, size_t *bad_len);

/* ------------------------------------------------------------------------ */
/* 3. libyaml                                                               */
/* ------------------------------------------------------------------------ */

/* What a reader allows of a document, and the notes its messages end with.
** The limits are the reader's knobs, documented where the reader defines
** them. */
typedef struct txt_yaml_rules {
  int max_nesting;               /* deepest nesting of lists and mappings */
  size_t max_anchors;            /* most anchors (&name); beyond: TXT_E_LIMIT */
  const char *nest_note;         /* ends the nesting message: "a config file nests 5" */
  const char *second_note;       /* ends the second-document message:
                                    "a sweep file holds one" */
} txt_yaml_rules;

/* Load the one YAML document of text[0..len) into *doc.  Steps:
**   1. check nesting and anchors on libyaml's event stream, which stops
**      at the first collection too deep, before libyaml's loader (whose
**      time is quadratic in both) ever sees the text;
**   2. load the first document;
**   3. refuse a second one.
** On TXT_OK the caller frees *doc with yaml_document_delete(); on failure
** there is nothing to free.  Syntax errors name their line. */
txt_status txt_yaml_load(const char *text, size_t len, const txt_yaml_rules *rules,
                         yaml_document_t *doc, txt_err *err);

/* A libyaml parser's failure as a txt_err (text[0..len) is its input, for
** the line of a reader error).  Returns TXT_E_NOMEM or TXT_E_SYNTAX. */
txt_status txt_yaml_error(const yaml_parser_t *ps, const char *text, size_t len, txt_err *err);

/* The 1-based line where node n starts. */
size_t txt_node_line(const yaml_node_t *n);

/* "mapping", "list" or "single value": n's kind, as messages name it. */
const char *txt_kind_name(const yaml_node_t *n);

/* The text of scalar n in *out ("" on failure); `what` names it in
** messages.  A list or mapping: TXT_E_SHAPE; a NUL byte inside:
** TXT_E_VALUE. */
txt_status txt_scalar(const yaml_node_t *n, const char *what, const char **out, txt_err *err);

/* The key and value nodes of pair pr of doc, and the key's text, which
** must be a scalar (as txt_scalar, `what` "key"). */
txt_status txt_pair_key(yaml_document_t *doc, const yaml_node_pair_t *pr,
                        const yaml_node_t **kn, const yaml_node_t **vn, const char **key,
                        txt_err *err);

#endif /* OCTRACE_TXT_H */
