/*
** t.h: the minimal test harness shared by octrace's C unit tests.
**
** A test program is a main() that calls T_CHECK / T_EQ_U64 and friends and
** ends with `return t_done();`.  A failed check prints the file, line, the
** expression and (for the _EQ forms) both values, and counts as a failure;
** the program keeps going so one run shows every broken check.  t_done()
** prints "N passed, M failed" and returns nonzero if anything failed, which
** ctest reads as the test's verdict.
**
** Random inputs come from t_rand64(), a fixed-seed splitmix64, so every run
** of a test sees the same values unless T_SEED is set in the environment.
*/
#ifndef OCTRACE_T_H
#define OCTRACE_T_H
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static unsigned long t_pass_, t_fail_;
static uint64_t t_state_ = 0x6f63747261636521ull; /* "octrace!" */

static inline int t_check_(int ok, const char *file, int line, const char *expr) {
  if (ok) { t_pass_++; return 1; }
  t_fail_++;
  fprintf(stderr, "%s:%d: check failed: %s\n", file, line, expr);
  return 0;
}
static inline int t_eq_u64_(uint64_t a, uint64_t b, const char *file, int line,
                            const char *ea, const char *eb) {
  if (a == b) { t_pass_++; return 1; }
  t_fail_++;
  fprintf(stderr, "%s:%d: %s == %s failed: %" PRIu64 " (0x%" PRIx64 ") != %" PRIu64
          " (0x%" PRIx64 ")\n", file, line, ea, eb, a, a, b, b);
  return 0;
}
#define T_CHECK(e) t_check_(!!(e), __FILE__, __LINE__, #e)
#define T_EQ_U64(a, b) t_eq_u64_((uint64_t)(a), (uint64_t)(b), __FILE__, __LINE__, #a, #b)
#define T_EQ_INT(a, b) t_eq_u64_((uint64_t)(int64_t)(a), (uint64_t)(int64_t)(b), __FILE__, __LINE__, #a, #b)

/* splitmix64; seeded from T_SEED when set. */
static inline uint64_t t_rand64(void) {
  static int seeded;
  if (!seeded) {
    const char *s = getenv("T_SEED");
    if (s) t_state_ = strtoull(s, NULL, 0);
    seeded = 1;
  }
  uint64_t z = (t_state_ += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
/* Uniform in [0, n), n > 0. */
static inline uint64_t t_randn(uint64_t n) { return t_rand64() % n; }

/* With fmt.h included first: a whole file through the formats module's one
** reader (NUL-terminated; *n gets its length when n is not NULL), or NULL. */
#ifdef OCTRACE_FMT_H
static inline char *t_slurp(const char *path, size_t *n) {
  char *buf;
  size_t len;
  fmt_error e;
  if (fmt_read_file(path, (size_t)-1, &buf, &len, &e) != FMT_OK) return NULL;
  if (n) *n = len;
  return buf;
}

/* A golden bad file's expectation, from the .err file beside it (DIR/NAME
** with its 5-character extension, .yaml or .json, replaced by .err): the
** status name that starts it into stname, and into head "PATH:" followed
** by the rest of its first line, the start of the one-line message that
** reading DIR/NAME (whose path goes into path) must give.  0, reported,
** when the .err file is missing or malformed. */
static inline int t_bad_expect(const char *dir, const char *name, char *path, size_t pn,
                               char stname[32], char *head, size_t hn) {
  char err[4096];
  int off = 0;
  snprintf(path, pn, "%s/%s", dir, name);
  snprintf(err, sizeof err, "%s/%.*s.err", dir, (int)(strlen(name) - 5), name);
  char *want = t_slurp(err, NULL);
  if (!T_CHECK(want != NULL && sscanf(want, "%31s %n", stname, &off) == 1 && off > 0)) {
    fprintf(stderr, "  missing or malformed %s\n", err);
    free(want);
    return 0;
  }
  char *phrase = want + off;
  phrase[strcspn(phrase, "\n")] = 0;
  snprintf(head, hn, "%s:%s", path, phrase);
  free(want);
  return 1;
}
#endif

/* Whether s ends with t. */
static inline int t_ends_with(const char *s, const char *t) {
  size_t a = strlen(s), b = strlen(t);
  return a >= b && !strcmp(s + a - b, t);
}

static inline int t_done(void) {
  printf("%lu passed, %lu failed\n", t_pass_, t_fail_);
  return t_fail_ ? 1 : 0;
}
#endif
