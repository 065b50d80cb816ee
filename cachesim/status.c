/*
** status.c: status codes and diagnostics of the cache simulator.
**
** Every fallible call of cachesim returns a cs_status; calls that read text
** or files also fill a cs_diag with one line for main() to print.  This file
** holds the three small pieces that turn them into English:
**
**   cs_strerror()  a static phrase per status code;
**   cs_how_name()  the word for how a level's numbers were obtained, as it
**                  appears in --explain and the JSON output;
**   cs_fail()      (cs_internal.h) fills a cs_diag (one line: control
**                  bytes of quoted text become '?', fmt_vline) and
**                  returns the status.
*/
#include "cs_internal.h"

#include <stdio.h>

const char *cs_strerror(cs_status s) {
  switch (s) {
  case CS_OK:         return "success";
  case CS_E_NOMEM:    return "out of memory";
  case CS_E_ARG:      return "invalid argument";
  case CS_E_IO:       return "I/O error";
  case CS_E_SYNTAX:   return "syntax error";
  case CS_E_KEY:      return "unknown or repeated key";
  case CS_E_VALUE:    return "invalid value";
  case CS_E_GEOMETRY: return "impossible cache geometry";
  case CS_E_POLICY:   return "unknown replacement policy";
  case CS_E_LEVEL:    return "depth without a cache";
  case CS_E_TRACE:    return "unreadable trace";
  case CS_E_LIMIT:    return "beyond a limit of this build";
  }
  return "unknown error";
}

const char *cs_how_name(cs_how h) {
  switch (h) {
  case CS_HOW_SIMULATED: return "simulated";
  case CS_HOW_BYPASS:    return "bypass";
  case CS_HOW_INFINITE:  return "infinite";
  case CS_HOW_FITS:      return "fits";
  case CS_HOW_CURVE:     return "curve";
  case CS_HOW_SAMPLED:   return "sampled";
  case CS_HOW_EMPTY:     return "empty";
  }
  return "unknown";
}

cs_status cs_fail(cs_diag *diag, cs_status st, const char *fmt, ...) {
  if (diag) {
    va_list ap;
    va_start(ap, fmt);
    fmt_vline(diag->msg, sizeof diag->msg, fmt, ap);
    va_end(ap);
    diag->status = st;
  }
  return st;
}
