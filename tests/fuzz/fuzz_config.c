/*
** fuzz_config.c: libFuzzer target for cachesim's config readers
** (cachesim/config.c, format in cachesim/config.md).
**
** Every input goes to all three text readers:
**   1. cs_config_parse, as a YAML/JSON config file;
**   2. cs_level_apply, as a compact --level spec (the text up to its first
**      NUL byte), applied to a copy of the thesis:4096 preset;
**   3. cs_preset, as a preset name (the same text).
** The seed corpus (corpus/config) holds good and bad config files and
** specs.  Rejecting the input is the normal outcome.  What must never
** happen is a crash, a leak, a hang or a sanitizer report; and the readers
** must keep their promises, checked here:
**   a. a failure fills the diag with the returned status and one line
**      (file errors start with the file's name), hands out no configs, and
**      leaves the config of a failed --level spec untouched;
**   b. what a reader accepts is sound: every config has a valid name and
**      passes cs_config_check at every trace depth (or fails it only with
**      CS_E_LEVEL, a depth without a cache), and its size is finite.
** replay.c runs the same function over the committed corpus under ctest.
*/
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "cs.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* a. */
static void check_failure(cs_status st, const cs_diag *d, const char *prefix) {
  if (d->status != st || !d->msg[0] || strchr(d->msg, '\n') ||
      strnlen(d->msg, sizeof d->msg) >= sizeof d->msg)
    abort();
  if (prefix && strncmp(d->msg, prefix, strlen(prefix))) abort();
}

/* b. */
static void check_config(const cs_config *c) {
  size_t n = strnlen(c->name, sizeof c->name);
  if (n < 1 || n > CS_NAME_MAX) abort();
  for (unsigned depth = 0; depth <= CS_MAX_LEVELS; depth++) {
    cs_diag d;
    cs_status st = cs_config_check(c, depth, &d);
    if (st != CS_OK && st != CS_E_LEVEL) abort();
    if (st != CS_OK) check_failure(st, &d, "config '");
    double b = cs_config_bytes(c, depth);
    if (!isfinite(b) || b < 0) abort();
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  cs_config *c = NULL, base, t;
  size_t n = 0;
  cs_diag d;
  cs_status st;

  /* 1. */
  memset(&d, 0, sizeof d);
  st = cs_config_parse((const char *)data, size, "fuzz.yaml", &c, &n, &d);
  if (st == CS_OK) {
    if (!c || n == 0) abort();
    for (size_t i = 0; i < n; i++) check_config(&c[i]);
    free(c);
  } else {
    if (c || n) abort();
    check_failure(st, &d, "fuzz.yaml:");
  }

  /* 2. */
  char *text = malloc(size + 1);
  if (!text) return 0;
  memcpy(text, data, size);
  text[size] = 0;
  if (cs_preset("thesis:4096", &base, &d) != CS_OK) abort();
  memcpy(&t, &base, sizeof t);         /* padding too: compared below */
  memset(&d, 0, sizeof d);
  st = cs_level_apply(&t, text, &d);
  if (st == CS_OK) {
    check_config(&t);
  } else {
    check_failure(st, &d, NULL);
    if (memcmp(&t, &base, sizeof t)) abort();
  }

  /* 3. */
  memset(&d, 0, sizeof d);
  st = cs_preset(text, &t, &d);
  if (st == CS_OK) check_config(&t);
  else check_failure(st, &d, NULL);
  free(text);
  return 0;
}
