/*
** status.c: status codes and error locations of the formats module.
**
** Every fallible function of the module returns an fmt_status and may fill
** an fmt_error saying where the problem was found.  This file turns both
** into English for main(), which is the only place that prints:
**
**   fmt_strerror()      a static phrase per status code;
**   fmt_error_format()  one line "<phrase>[: <what>][: <errno text>]
**                       [ (chunk C, offset O)]";
**   fmt_seterr()        (fmt_internal.h) the helper that fills an fmt_error;
**   fmt_vline()         printf into a buffer as one line (control bytes of
**                       quoted text become '?'), under every diag writer;
**   fmt_cli_fail()      main()'s error line, "prog: message", on stderr.
**
** The phrases are lower case without a final period so that main() can
** embed them: "trace.oct: checksum mismatch: header checksum (offset 0)".
*/
#ifndef _GNU_SOURCE
#define _GNU_SOURCE 1                    /* strerror_r, strnlen */
#endif
#include "fmt_internal.h"

#include <errno.h>
#include <inttypes.h>
#include <stdarg.h>
#include <string.h>

const char *fmt_strerror(fmt_status s) {
  switch (s) {
  case FMT_OK:           return "success";
  case FMT_E_IO:         return "I/O error";
  case FMT_E_NOMEM:      return "out of memory";
  case FMT_E_ARG:        return "invalid argument";
  case FMT_E_MAGIC:      return "wrong magic number (not an octrace trace)";
  case FMT_E_VERSION:    return "unsupported format version";
  case FMT_E_TRUNCATED:  return "file truncated";
  case FMT_E_NO_FOOTER:  return "missing footer";
  case FMT_E_CHECKSUM:   return "checksum mismatch";
  case FMT_E_RESERVED:   return "reserved field not zero";
  case FMT_E_CORRUPT:    return "inconsistent fields (corrupt file)";
  case FMT_E_CHUNK_TYPE: return "unknown chunk type";
  case FMT_E_CODEC:      return "unknown payload codec";
  case FMT_E_ZSTD:       return "zstd error";
  case FMT_E_SYMBOL:     return "invalid record symbol";
  case FMT_E_LIMIT:      return "value beyond a format limit";
  case FMT_E_STATE:      return "call out of order";
  }
  return "unknown error";
}

fmt_status fmt_seterr(fmt_error *err, fmt_status st, int64_t offset,
                      int64_t chunk, const char *what) {
  if (err) {
    int saved = errno;
    err->status = st;
    err->offset = offset;
    err->chunk = chunk;
    err->sys_errno = st == FMT_E_IO ? saved : 0;
    err->what[0] = 0;
    if (what) {
      size_t n = strlen(what);
      if (n > sizeof err->what - 1) n = sizeof err->what - 1;
      memcpy(err->what, what, n);
      err->what[n] = 0;
    }
    errno = saved;
  }
  return st;
}

/* The text of errno e, without the thread-unsafe strerror().  glibc offers
** the GNU strerror_r (returns a pointer, maybe not into buf) when
** _GNU_SOURCE is defined and the XSI one (returns 0 on success) otherwise. */
static const char *errno_text(int e, char *buf, size_t n) {
#if defined(__GLIBC__) && defined(_GNU_SOURCE)
  return strerror_r(e, buf, n);
#else
  if (strerror_r(e, buf, n) != 0) snprintf(buf, n, "error %d", e);
  return buf;
#endif
}

/* Append printf output to buf[*pos..n), keeping buf NUL terminated and
** clamping *pos at n-1 once the buffer is full. */
static void append(char *buf, size_t n, size_t *pos, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void append(char *buf, size_t n, size_t *pos, const char *fmt, ...) {
  va_list ap;
  int k;
  if (*pos >= n - 1) return;
  va_start(ap, fmt);
  k = vsnprintf(buf + *pos, n - *pos, fmt, ap);
  va_end(ap);
  if (k < 0) return;
  *pos += (size_t)k;
  if (*pos > n - 1) *pos = n - 1;
}

/*
** Format err as one line into buf (n bytes, n may be 0).  Steps:
**
**   1. The status phrase.
**   2. ": <what>" when what is not empty.
**   3. ": <strerror(sys_errno)>" for FMT_E_IO with a nonzero errno.
**   4. " (chunk C, offset O)", " (chunk C)" or " (offset O)" for the
**      fields that are not -1.
**
** A NULL err formats as "no error information".  The result is truncated to
** fit; buf is returned.
*/
char *fmt_error_format(const fmt_error *err, char *buf, size_t n) {
  size_t pos = 0;
  char ebuf[128];
  if (!buf || n == 0) return buf;
  buf[0] = 0;
  if (!err) {
    append(buf, n, &pos, "no error information");
    return buf;
  }
  append(buf, n, &pos, "%s", fmt_strerror(err->status));         /* 1 */
  if (err->what[0])                                               /* 2 */
    append(buf, n, &pos, ": %.*s", (int)strnlen(err->what, sizeof err->what),
           err->what);
  if (err->status == FMT_E_IO && err->sys_errno != 0)             /* 3 */
    append(buf, n, &pos, ": %s", errno_text(err->sys_errno, ebuf, sizeof ebuf));
  if (err->chunk >= 0 && err->offset >= 0)                        /* 4 */
    append(buf, n, &pos, " (chunk %" PRId64 ", offset %" PRId64 ")",
           err->chunk, err->offset);
  else if (err->chunk >= 0)
    append(buf, n, &pos, " (chunk %" PRId64 ")", err->chunk);
  else if (err->offset >= 0)
    append(buf, n, &pos, " (offset %" PRId64 ")", err->offset);
  return buf;
}

char *fmt_vline(char *dst, size_t cap, const char *fmt, va_list ap) {
  if (!dst || cap == 0) return dst;
  vsnprintf(dst, cap, fmt, ap);
  for (char *c = dst; *c; c++)
    if ((unsigned char)*c < 0x20 || *c == 0x7f) *c = '?';
  return dst;
}

/* The longest message fmt_cli_fail prints, with its NUL; a longer one is
** cut.  Default 4096: more than any tool's message needs (one path and a
** diag of at most 512 bytes). */
#define FMT_CLI_LINE 4096

int fmt_cli_fail(int code, const char *prog, const char *fmt, ...) {
  char line[FMT_CLI_LINE];
  va_list ap;
  va_start(ap, fmt);
  fmt_vline(line, sizeof line, fmt, ap);
  va_end(ap);
  fprintf(stderr, "%s: %s\n", prog, line);
  return code;
}
