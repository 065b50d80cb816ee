/*
** results.c: the sweep's results file (sweeps/sweep.md, "Results").
**
** A results file is a long-form CSV: one header line, then one row per
** (design point, unit, level) with every factor as a column, the point's
** key, its trace's key, `point_rows` (how many rows the point has) and
** cachesim's columns (cs_csv_columns()).  The runner appends all the rows
** of a trace's points with one write() and an fsync, so a crash (kill -9
** included) can leave at most one batch cut short: a last line without its
** newline, or a point with fewer rows than its point_rows says.
**
** sw_results_load() reads a file, and with repair set, drops such a tail
** and such points and rewrites the file atomically (temporary file and
** rename), so that what remains is exactly the completed points.  It also
** returns the set of completed point keys, which is how `sweep run`
** resumes.  sw_results_merge() unites files from many hosts: rows are keyed
** by (point, unit, level); a key seen twice must have identical rows (the
** same point simulated twice gives the same numbers), so merging is
** idempotent, and the output has each complete point once.
*/
#include "sw.h"
#include "sw_internal.h"

#include <errno.h>
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmt.h"

sw_status sw_fail(sw_diag *diag, sw_status st, const char *fmt, ...) {
  if (diag) {
    va_list ap;
    va_start(ap, fmt);
    fmt_vline(diag->msg, sizeof diag->msg, fmt, ap);
    va_end(ap);
    diag->status = st;
  }
  return st;
}

/* The header line of a results file (without the newline). */
const char *sw_results_header(void) {
  static char h[1024];
  if (!h[0]) {
    size_t n = 0;
    for (int i = 0; i < SW_T_NTRACE; i++)
      n += (size_t)snprintf(h + n, sizeof h - n, "%s,", sw_trace_factor_name(i));
    n += (size_t)snprintf(h + n, sizeof h - n, "camera,");
    for (int i = 0; i < SW_C_NCACHE; i++)
      n += (size_t)snprintf(h + n, sizeof h - n, "%s,", sw_cache_factor_name(i));
    snprintf(h + n, sizeof h - n, "point,trace_key,point_rows,%s", cs_csv_columns());
  }
  return h;
}

/* Field k of a CSV line (no quoted commas inside the fields we key on:
** factor levels are checked by the spec reader). */
static int field(const char *line, int k, char *out, size_t n) {
  const char *p = line;
  for (int i = 0; i < k; i++) {
    if (*p == '"') {                     /* skip a quoted field */
      for (p++; *p && !(*p == '"' && p[1] != '"'); p += *p == '"' ? 2 : 1) {}
      if (*p) p++;
    } else {
      while (*p && *p != ',') p++;
    }
    if (*p != ',') return 0;
    p++;
  }
  size_t m = strcspn(p, ",\n");
  if (m >= n) return 0;
  memcpy(out, p, m);
  out[m] = 0;
  return 1;
}

static int column_of(const char *name) {
  const char *h = sw_results_header();
  int k = 0;
  size_t len = strlen(name);
  for (const char *p = h;; k++) {
    const char *e = strchr(p, ',');
    size_t m = e ? (size_t)(e - p) : strlen(p);
    if (m == len && !memcmp(p, name, len)) return k;
    if (!e) return -1;
    p = e + 1;
  }
}

/* Read the whole file; NULL (with errno) if it cannot be read.  Results
** files have no size limit but memory. */
static char *slurp(const char *path, size_t *len) {
  char *buf;
  fmt_error fe;
  memset(&fe, 0, sizeof fe);
  fmt_status st = fmt_read_file(path, SIZE_MAX, &buf, len, &fe);
  if (st == FMT_OK) return buf;
  errno = st == FMT_E_IO ? fe.sys_errno : ENOMEM;
  return NULL;
}

/* A line's point key and its point_rows; 0 if the line is malformed. */
static int line_point(const char *line, uint64_t *key, unsigned long *rows) {
  static int kp = -2, kr = -2;
  if (kp == -2) { kp = column_of("point"); kr = column_of("point_rows"); }
  char a[64], b[32];
  if (!field(line, kp, a, sizeof a) || !field(line, kr, b, sizeof b)) return 0;
  char *end;
  *key = strtoull(a[0] == 'p' ? a + 1 : a, &end, 16);
  if (*end || a[0] != 'p') return 0;
  *rows = strtoul(b, &end, 10);
  return !*end && *rows > 0;
}

typedef struct pcount {
  uint64_t key;                  /* the point */
  unsigned long want;            /* its point_rows */
  unsigned long got;             /* rows found */
  int mixed;                     /* its rows disagree on point_rows */
} pcount;

static int pc_cmp(const void *a, const void *b) {
  uint64_t x = ((const pcount *)a)->key, y = ((const pcount *)b)->key;
  return x < y ? -1 : x > y;
}

/* Count the rows of each point of the lines in buf[0..n): a sorted array.
** A point is complete when it has as many rows as they all say. */
static pcount *count_points(char **lines, size_t nl, size_t *np) {
  pcount *v = malloc((nl + 1) * sizeof *v);
  if (!v) return NULL;
  size_t k = 0;
  for (size_t i = 0; i < nl; i++) {
    uint64_t key;
    unsigned long rows;
    if (!line_point(lines[i], &key, &rows)) continue;
    v[k++] = (pcount){key, rows, 1, 0};
  }
  qsort(v, k, sizeof *v, pc_cmp);
  size_t m = 0;
  for (size_t i = 0; i < k; i++) {
    if (m && v[m - 1].key == v[i].key) {
      v[m - 1].got++;
      v[m - 1].mixed |= v[m - 1].want != v[i].want;
      continue;
    }
    v[m++] = v[i];
  }
  *np = m;
  return v;
}

static const pcount *find_point(const pcount *v, size_t n, uint64_t key) {
  pcount k = {key, 0, 0, 0};
  return bsearch(&k, v, n, sizeof *v, pc_cmp);
}

/* Write the header and the given lines to path atomically. */
static sw_status write_lines(const char *path, char **lines, size_t nl, const uint8_t *keep,
                             sw_diag *diag) {
  fmt_afile *af;
  fmt_error fe;
  char eb[200];
  if (fmt_afile_open(path, &af, &fe))
    return sw_fail(diag, SW_E_IO, "%s: %s", path, fmt_error_format(&fe, eb, sizeof eb));
  FILE *f = fmt_afile_stream(af);
  fprintf(f, "%s\n", sw_results_header());
  for (size_t i = 0; i < nl; i++)
    if (!keep || keep[i]) fprintf(f, "%s\n", lines[i]);
  sw_status st = SW_OK;
  if (fmt_afile_commit(af, &fe))
    st = sw_fail(diag, SW_E_IO, "%s: %s", path, fmt_error_format(&fe, eb, sizeof eb));
  fmt_afile_free(af);
  return st;
}

/* Split buf into lines in place; a last line without '\n' is reported in
** *partial and not returned.  Returns the line array (header included). */
static char **split_lines(char *buf, size_t len, size_t *nl, int *partial) {
  size_t cap = 1024, n = 0;
  char **v = malloc(cap * sizeof *v);
  *partial = 0;
  *nl = 0;
  if (!v) return NULL;
  char *p = buf, *end = buf + len;
  while (p < end) {
    char *nlp = memchr(p, '\n', (size_t)(end - p));
    if (!nlp) { *partial = 1; break; }
    *nlp = 0;
    if (memchr(p, 0, (size_t)(nlp - p))) *p = 0;   /* a NUL inside: malformed */
    if (n == cap) {
      char **q = realloc(v, 2 * cap * sizeof *v);
      if (!q) { free(v); return NULL; }
      v = q;
      cap *= 2;
    }
    v[n++] = p;
    p = nlp + 1;
  }
  *nl = n;
  return v;
}

/* Load (and with repair, mend) a results file.  A missing file is an empty
** one.  *done gets the sorted keys of the complete points. */
sw_status sw_results_load(const char *path, int repair, uint64_t **done, size_t *ndone,
                          size_t *dropped, sw_diag *diag) {
  *done = NULL;
  *ndone = 0;
  if (dropped) *dropped = 0;
  size_t len;
  char *buf = slurp(path, &len);
  if (!buf) {
    if (errno == ENOENT) return SW_OK;
    return sw_fail(diag, SW_E_IO, "%s: %s", path, strerror(errno));
  }
  size_t nl;
  int partial;
  char **lines = split_lines(buf, len, &nl, &partial);
  if (!lines) { free(buf); return sw_fail(diag, SW_E_NOMEM, "out of memory"); }
  sw_status st = SW_OK;
  if (nl == 0 && !partial) {              /* empty file: treat as new */
    free(lines);
    free(buf);
    return SW_OK;
  }
  if (nl == 0 || strcmp(lines[0], sw_results_header())) {
    st = sw_fail(diag, SW_E_RESULTS, "%s: not a results file of this version (its header "
                 "differs from sweep's)", path);
    free(lines);
    free(buf);
    return st;
  }
  size_t np;
  pcount *pc = count_points(lines + 1, nl - 1, &np);
  uint8_t *keep = calloc(nl, 1);
  uint64_t *keys = malloc((np + 1) * sizeof *keys);
  if (!pc || !keep || !keys) st = sw_fail(diag, SW_E_NOMEM, "out of memory");
  size_t bad = partial, nk = 0;
  for (size_t i = 1; i < nl && !st; i++) {
    uint64_t key;
    unsigned long rows;
    const pcount *c = line_point(lines[i], &key, &rows) ? find_point(pc, np, key) : NULL;
    keep[i] = c && !c->mixed && c->got == c->want && rows == c->want;
    if (!keep[i]) bad++;
  }
  for (size_t i = 0; i < np && !st; i++)
    if (!pc[i].mixed && pc[i].got == pc[i].want) keys[nk++] = pc[i].key;
  if (!st && bad && !repair)
    st = sw_fail(diag, SW_E_RESULTS, "%s: %zu rows of incomplete points (a run was "
                 "interrupted); `sweep run` repairs it", path, bad);
  if (!st && bad) st = write_lines(path, lines + 1, nl - 1, keep + 1, diag);
  if (dropped) *dropped = bad;
  free(pc);
  free(keep);
  free(lines);
  free(buf);
  if (st) { free(keys); return st; }
  *done = keys;
  *ndone = nk;
  return SW_OK;
}

int sw_results_has(const uint64_t *done, size_t ndone, uint64_t key) {
  size_t lo = 0, hi = ndone;
  while (lo < hi) {
    size_t mid = (lo + hi) / 2;
    if (done[mid] < key) lo = mid + 1;
    else hi = mid;
  }
  return lo < ndone && done[lo] == key;
}

/* The (point, unit, level) identity of a row, as text. */
static int row_id(const char *line, char *out, size_t n) {
  static int kp = -2, ku, kl;
  if (kp == -2) { kp = column_of("point"); ku = column_of("unit"); kl = column_of("level"); }
  char a[64], b[32], c[32];
  if (!field(line, kp, a, sizeof a) || !field(line, ku, b, sizeof b) ||
      !field(line, kl, c, sizeof c))
    return 0;
  snprintf(out, n, "%s/%s/%s", a, b, c);
  return 1;
}

typedef struct rowref { char id[128]; char *line; size_t order; } rowref;

static int rr_cmp(const void *a, const void *b) {
  const rowref *x = a, *y = b;
  int c = strcmp(x->id, y->id);
  return c ? c : (x->order < y->order ? -1 : x->order > y->order);
}
static int rr_order(const void *a, const void *b) {
  const rowref *x = a, *y = b;
  return x->order < y->order ? -1 : x->order > y->order;
}

/* Merge: 1. read every input (each must have the header); 2. key every
** row, drop rows of incomplete points; 3. sort by key: equal keys must
** have equal rows, keep the first; drop points left short by that;
** 4. write in input order, atomically. */
sw_status sw_results_merge(const char *const *inputs, size_t n, const char *out, size_t *rows,
                           sw_diag *diag) {
  sw_status st = SW_OK;
  char **bufs = calloc(n + 1, sizeof *bufs);
  rowref *rr = NULL;
  size_t nrr = 0, caprr = 0;
  char **all = NULL;
  if (!bufs) return sw_fail(diag, SW_E_NOMEM, "out of memory");
  for (size_t i = 0; i < n && !st; i++) {                               /* 1 */
    size_t len, nl;
    int partial;
    if (!(bufs[i] = slurp(inputs[i], &len))) {
      st = sw_fail(diag, SW_E_IO, "%s: %s", inputs[i], strerror(errno));
      break;
    }
    char **lines = split_lines(bufs[i], len, &nl, &partial);
    if (!lines) { st = sw_fail(diag, SW_E_NOMEM, "out of memory"); break; }
    if (nl == 0 || strcmp(lines[0], sw_results_header())) {
      st = sw_fail(diag, SW_E_RESULTS, "%s: not a results file of this version", inputs[i]);
      free(lines);
      break;
    }
    size_t np;                                                          /* 2 */
    pcount *pc = count_points(lines + 1, nl - 1, &np);
    for (size_t j = 1; j < nl && pc && !st; j++) {
      uint64_t key;
      unsigned long want;
      const pcount *c = line_point(lines[j], &key, &want) ? find_point(pc, np, key) : NULL;
      if (!c || c->mixed || c->got != c->want) continue;
      if (nrr == caprr) {
        caprr = caprr ? 2 * caprr : 4096;
        rowref *q = realloc(rr, caprr * sizeof *q);
        if (!q) { st = sw_fail(diag, SW_E_NOMEM, "out of memory"); break; }
        rr = q;
      }
      rowref *r = &rr[nrr];
      if (!row_id(lines[j], r->id, sizeof r->id)) continue;
      r->line = lines[j];
      r->order = nrr++;
    }
    if (!pc) st = sw_fail(diag, SW_E_NOMEM, "out of memory");
    free(pc);
    free(lines);
  }
  size_t kept = 0;
  if (!st && nrr) {                                                     /* 3 */
    qsort(rr, nrr, sizeof *rr, rr_cmp);
    for (size_t i = 0; i < nrr && !st; i++) {
      if (kept && !strcmp(rr[kept - 1].id, rr[i].id)) {
        if (strcmp(rr[kept - 1].line, rr[i].line))
          st = sw_fail(diag, SW_E_RESULTS, "row %s differs between inputs (were they made by "
                       "different versions?)", rr[i].id);
        continue;
      }
      rr[kept++] = rr[i];
    }
    qsort(rr, kept, sizeof *rr, rr_order);
  }
  if (!st && !(all = malloc((kept + 1) * sizeof *all))) st = sw_fail(diag, SW_E_NOMEM, "out of memory");
  for (size_t i = 0; !st && i < kept; i++) all[i] = rr[i].line;
  /* A point whose rows repeat one (unit, level) is one fewer row short
  ** after the dedupe: drop the points that are no longer complete. */
  size_t np2 = 0, nk = 0;
  pcount *pc2 = !st ? count_points(all, kept, &np2) : NULL;
  if (!st && !pc2) st = sw_fail(diag, SW_E_NOMEM, "out of memory");
  for (size_t i = 0; !st && i < kept; i++) {
    uint64_t key;
    unsigned long want;
    const pcount *c = line_point(all[i], &key, &want) ? find_point(pc2, np2, key) : NULL;
    if (c && !c->mixed && c->got == c->want) all[nk++] = all[i];
  }
  kept = nk;
  free(pc2);
  if (!st) st = write_lines(out, all, kept, NULL, diag);                /* 4 */
  if (rows) *rows = kept;
  free(all);
  free(rr);
  for (size_t i = 0; i < n; i++) free(bufs[i]);
  free(bufs);
  return st;
}
