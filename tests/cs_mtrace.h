/*
** cs_mtrace.h: traces built in memory for cachesim's tests, shared by
** test_cachesim.c and test_cachesim_l2.c.
**
**   mtrace        every unit's reads with its ray boundaries;
**   mt_new/free, mt_read, mt_end_ray   building one;
**   mt_ref        the same reads as the reference simulator takes them;
**   mt_write      written through the formats codec into mt_tmpdir, in
**                 chunks closed past a given number of reads;
**   child_exists, pick_child   the sparse octree that the octree-like
**                 generators walk (child o of p exists when a hash of
**                 (p, o) says so: about 3 in 8, at least one);
**   run_path      cs_run_trace over a written trace.
**
** The including test sets mt_tmpdir and includes t.h, refsim.h, cs.h and
** fmt.h first.
*/
#ifndef OCTRACE_TESTS_CS_MTRACE_H
#define OCTRACE_TESTS_CS_MTRACE_H

#include <stdio.h>
#include <stdlib.h>

/* The reads of each unit and its ray boundaries, as they will be written. */
typedef struct mtrace {
  unsigned depth, units;
  uint64_t **codes;              /* codes[u][0..n[u]) */
  size_t *n, *cap;
  size_t **start;                /* start[u][0..nrays[u]]: ray boundaries */
  size_t *nrays, *rcap;
} mtrace;

static char mt_tmpdir[256];      /* where mt_write puts its traces */

static mtrace *mt_new(unsigned depth, unsigned units) {
  mtrace *m = calloc(1, sizeof *m);
  m->depth = depth;
  m->units = units;
  m->codes = calloc(units, sizeof *m->codes);
  m->n = calloc(units, sizeof *m->n);
  m->cap = calloc(units, sizeof *m->cap);
  m->start = calloc(units, sizeof *m->start);
  m->nrays = calloc(units, sizeof *m->nrays);
  m->rcap = calloc(units, sizeof *m->rcap);
  for (unsigned u = 0; u < units; u++) {
    m->rcap[u] = 64;
    m->start[u] = calloc(m->rcap[u], sizeof **m->start);   /* start[u][0] = 0 */
  }
  return m;
}

static void mt_free(mtrace *m) {
  if (!m) return;
  for (unsigned u = 0; u < m->units; u++) { free(m->codes[u]); free(m->start[u]); }
  free(m->codes); free(m->n); free(m->cap); free(m->start); free(m->nrays); free(m->rcap);
  free(m);
}

static void mt_read(mtrace *m, unsigned u, uint64_t code) {
  if (m->n[u] == m->cap[u]) {
    m->cap[u] = m->cap[u] ? 2 * m->cap[u] : 256;
    m->codes[u] = realloc(m->codes[u], m->cap[u] * sizeof **m->codes);
  }
  m->codes[u][m->n[u]++] = code;
}

/* Close unit u's open ray (it may be empty). */
static void mt_end_ray(mtrace *m, unsigned u) {
  if (m->nrays[u] + 2 > m->rcap[u]) {
    m->rcap[u] *= 2;
    m->start[u] = realloc(m->start[u], m->rcap[u] * sizeof **m->start);
  }
  m->start[u][++m->nrays[u]] = m->n[u];
}

static ref_trace_rays mt_ref(const mtrace *m) {
  ref_trace_rays t = {{m->depth, m->units, m->codes, m->n}, m->start, m->nrays};
  return t;
}

/* Write m to mt_tmpdir/name in chunks closed past `chunk` reads; creator
** names the test in the header.  Odd rays are marked as hits. */
static int mt_write(const mtrace *m, const char *name, const char *creator, uint32_t chunk,
                    char *path, size_t pn) {
  snprintf(path, pn, "%s/%s", mt_tmpdir, name);
  fmt_trace_header h;
  fmt_trace_header_init(&h);
  h.depth = m->depth;
  h.units = m->units;
  h.width = 64;
  h.height = 48;
  h.tile = 4;
  snprintf(h.scene, sizeof h.scene, "%s", name);
  snprintf(h.creator, sizeof h.creator, "%s", creator);
  fmt_write_opts o;
  fmt_write_opts_default(&o);
  o.chunk_accesses = chunk;
  fmt_trace_writer *w;
  fmt_error e;
  if (!T_EQ_INT(fmt_tw_create(path, &h, &o, &w, &e), FMT_OK)) return -1;
  int ok = 1;
  static const uint64_t none[1] = {1};
  for (unsigned u = 0; u < m->units; u++)
    for (size_t r = 0; r < m->nrays[u]; r++) {
      size_t a = m->start[u][r], len = m->start[u][r + 1] - a;
      if (fmt_tw_ray(w, u, len ? m->codes[u] + a : none, len, (int)(r & 1)) != FMT_OK) ok = 0;
    }
  T_CHECK(ok);
  int rc = T_EQ_INT(fmt_tw_close(w, &e), FMT_OK) ? 0 : -1;
  fmt_tw_free(w);
  return ok ? rc : -1;
}

static uint64_t mt_hmix(uint64_t z) {
  z = (z ^ (z >> 31)) * 0x7fb5d329728ea185ull;
  z = (z ^ (z >> 27)) * 0x81dadef4bc2dd44dull;
  return z ^ (z >> 33);
}
static int child_exists(uint64_t p, unsigned o) {
  if (mt_hmix(p * 8 + o) % 8 < 3) return 1;
  return o == (unsigned)(mt_hmix(p) % 8);        /* every node has one */
}
/* A child of p that exists, chosen with the generator g. */
static uint64_t pick_child(uint64_t p, uint64_t (*g)(void)) {
  for (;;) {
    unsigned o = (unsigned)(g() % 8);
    if (child_exists(p, o)) return p << 3 | o;
  }
}

/* cs_run_opts.block of the runs run_path makes: 0 (its default), or what
** a test sets for a while. */
static uint32_t run_path_block;

/* Run configs over the trace at path; NULL (and *st) on failure. */
static cs_run *run_path(const char *path, const cs_config *cf, size_t n, int analytic,
                        unsigned threads, int three_c, cs_status *st, cs_diag *diag) {
  fmt_trace_reader *r;
  fmt_error e;
  *st = CS_E_TRACE;
  diag->msg[0] = 0;
  if (fmt_tr_open(path, &r, &e) != FMT_OK) return NULL;
  cs_run_opts o;
  cs_run_opts_default(&o);
  o.analytic = analytic;
  o.threads = threads;
  o.three_c = three_c;
  o.block = run_path_block;
  cs_run *run = (cs_run *)0x1;                   /* must be cleared on failure */
  *st = cs_run_trace(r, cf, n, &o, &run, diag);
  if (*st != CS_OK) T_CHECK(run == NULL);
  fmt_tr_free(r);
  return *st == CS_OK ? run : NULL;
}

#endif /* OCTRACE_TESTS_CS_MTRACE_H */
