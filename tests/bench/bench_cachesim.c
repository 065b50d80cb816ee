/*
** bench_cachesim.c: the cache simulator's speed benchmark (bench_cachesim).
**
**   bench_cachesim TRACE [--reps N] [--ref-accesses N] [--out FILE]
**
** Issue 4 section 5 asks for four figures on a real trace (bunny, depth 10,
** 1920x1080, 2x2 tiles), each with decode included, and for the ratio to a
** naive simulator run in the same process.  This program measures, on one
** thread each (so the figures are per core), the best of --reps runs of:
**
**   1. decode only: every chunk through one fmt_decoder, the floor under
**      every other figure;
**   2. one config, `thesis:4096` with 8-way LRU at every depth that has
**      more than 8 lines (cs_run_trace, 3C off): first with a fresh
**      decoder each run, as one cachesim command pays (its first chunk's
**      buffers are page-faulted in), then, like every later figure, with
**      one decoder reused from run to run, as a sweep's workers and the
**      decode-only figure do; with the analytic decisions on (the default)
**      and off (every level replayed);
**   3. the same with the 3C split on (one stack-distance pass per
**      simulated level), and the same geometry under each policy of the
**      registry with every level replayed;
**   4. three batches of 64 configs in one pass each (batch64() below: all
**      LRU; LRU mixed with SRRIP; SRRIP configs that differ at one depth),
**      reported as config-accesses/s, with the analytic decisions
**      (including the shared all-associativity pass for LRU and the
**      sharing of caches that several configs have) on, and off (every
**      cache replayed, one run); and a batch of 512 (batch_policies():
**      8 policies at one depth), best of 2, with the runner's choice of
**      block and with blocks of 65536 reads, whose ratio is what the big
**      blocks of caches that take tens of megabytes are worth;
**   5. the exact curve: cs_curves_trace, fully associative LRU at every
**      capacity, every (unit, level);
**   6. the naive reference simulator of the tests (tests/refsim.h: arrays,
**      linear search, and a move-to-front LRU array for the 3C split) on
**      the same config; it is slow, so it replays only the first
**      --ref-accesses reads of each level (default 200000) and its rate is
**      taken over those.  The ratio printed is figure 2 (analytic off, so
**      both replay every level) over it.
**
** Accesses are the trace's node reads; a run of 64 configs over A reads
** counts 64 A config-accesses.  The report names the CPU the process ran
** on at its start and at its end (sched_getcpu): on the 2-vCPU VM of
** results/bench the two vCPUs differed by up to 40% at times, in either
** direction, so a comparison of two builds should pin both to one
** (taskset -c N).  The report is Markdown, to stdout and,
** with --out, atomically to a file.  Exit status 0, 1 on a failure, 2 on a
** bad command line.
*/
#include "cs.h"
#include "fmt.h"
#include "refsim.h"

#include <inttypes.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/utsname.h>
#include <time.h>

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int fail(const char *what, const char *msg) {
  fprintf(stderr, "bench_cachesim: %s: %s\n", what, msg);
  return 1;
}

/* thesis:4096 with 8 ways of policy p (NULL: LRU) wherever a level has
** more than 8 lines. */
static int thesis8(cs_config *c, const cs_policy_ops *p) {
  cs_diag dg;
  if (cs_preset("thesis:4096", c, &dg)) return -1;
  for (unsigned d = 0; d < CS_MAX_LEVELS; d++) {
    cs_level_cfg *l = c->level[d].kind == CS_KIND_CACHE ? &c->level[d] : NULL;
    if (l && l->lines > 8) {
      l->ways = 8;
      if (p) l->policy = p;
    }
  }
  if (c->deflt.kind == CS_KIND_CACHE && c->deflt.lines > 8) {
    c->deflt.ways = 8;
    if (p) c->deflt.policy = p;
  }
  snprintf(c->name, sizeof c->name, "thesis:4096/8way");
  return 0;
}

/* The 64-config batches:
**   BATCH_LRU    at every depth below the thesis's first three, lines
**                512 * 2^k (k = 0..7) x ways 1, 2, 4, ..., 128, all LRU
**                (the shape of a thesis-style sweep of sizes and
**                associativities);
**   BATCH_MIXED  there, lines 512 * 2^k x ways 1, 2, 4, 8 x LRU and SRRIP;
**   BATCH_DEEP   thesis:4096 with 8-way SRRIP wherever a level has more
**                than 8 lines, except at depth `deep`, which takes lines
**                512 * 2^k x ways 1-128 of SRRIP (a sweep of one depth's
**                cache: the other depths are the same cache in every
**                config, simulated once). */
enum { BATCH_LRU, BATCH_MIXED, BATCH_DEEP };
static int batch64(cs_config *v, int kind, unsigned deep) {
  size_t n = 0;
  const cs_policy_ops *srrip = cs_policy_find("srrip");
  for (int k = 0; k < 8; k++)
    for (int j = 0; j < 8; j++) {
      cs_config *c = &v[n++];
      cs_diag dg;
      if (kind == BATCH_DEEP ? thesis8(c, srrip) != 0 : cs_preset("thesis:4096", c, &dg) != CS_OK)
        return -1;
      snprintf(c->name, sizeof c->name, "b%zu", n);
      if (kind == BATCH_DEEP) {
        c->level[deep] = c->deflt;
        c->level[deep].lines = 512ull << k;
        c->level[deep].ways = 1u << j;
        continue;
      }
      c->deflt.lines = 512ull << k;
      c->deflt.ways = kind == BATCH_MIXED ? 1u << (j >> 1) : 1u << j;
      c->deflt.policy = cs_policy_find(kind == BATCH_MIXED && (j & 1) ? "srrip" : "lru");
    }
  return 0;
}

/* The big batch: thesis:4096 with 8-way SRRIP wherever a level has more
** than 8 lines, except at depth `deep`, which takes lines 512 * 2^k x
** ways 1-128 (k, j = 0..7) under each of 8 policies: 512 configs, whose
** replayed caches take tens of megabytes (so the runner takes big blocks,
** cachesim/cs_internal.h CS_BLOCK). */
#define BIG_BATCH 512
static int batch_policies(cs_config *v, unsigned deep) {
  static const char *const pols[8] = {"lru", "fifo", "random", "plru",
                                       "nru", "lip",  "srrip",  "drrip"};
  const cs_policy_ops *srrip = cs_policy_find("srrip");
  size_t n = 0;
  for (int p = 0; p < 8; p++)
    for (int k = 0; k < 8; k++)
      for (int j = 0; j < 8; j++) {
        cs_config *c = &v[n++];
        if (thesis8(c, srrip)) return -1;
        snprintf(c->name, sizeof c->name, "p%zu", n);
        c->level[deep] = c->deflt;
        c->level[deep].lines = 512ull << k;
        c->level[deep].ways = 1u << j;
        if (!(c->level[deep].policy = cs_policy_find(pols[p]))) return -1;
      }
  return 0;
}

static fmt_decoder *warm;       /* the decoder reused by time_run, or NULL */
static uint32_t run_block;      /* cs_run_opts.block of time_run's runs (0: the runner's) */

static double time_run(fmt_trace_reader *r, const cs_config *c, size_t n, int analytic,
                       int three_c, int reps, uint64_t *misses) {
  double best = 1e30;
  for (int i = 0; i < reps; i++) {
    cs_run_opts o;
    cs_run_opts_default(&o);
    o.threads = 1;
    o.analytic = analytic;
    o.three_c = three_c;
    o.decoder = warm;
    o.block = run_block;
    cs_run *run = NULL;
    cs_diag dg;
    double t0 = now();
    if (cs_run_trace(r, c, n, &o, &run, &dg)) {
      fprintf(stderr, "bench_cachesim: %s\n", dg.msg);
      exit(1);
    }
    double t = now() - t0;
    if (t < best) best = t;
    uint64_t m = 0;
    for (size_t k = 0; k < cs_run_result_count(run); k++) {
      const cs_result *x = cs_run_result(run, k);
      if (x->unit == CS_UNIT_ALL && x->level == CS_LEVEL_TOTAL) m += x->misses;
    }
    if (misses) *misses = m;
    cs_run_free(run);
  }
  return best;
}

int main(int argc, char **argv) {
  const int cpu0 = sched_getcpu();
  const char *trace = NULL, *out = NULL;
  int reps = 5;
  long ref_acc = 200000;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--reps") && i + 1 < argc) reps = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--ref-accesses") && i + 1 < argc) ref_acc = atol(argv[++i]);
    else if (!strcmp(argv[i], "--out") && i + 1 < argc) out = argv[++i];
    else if (argv[i][0] != '-' && !trace) trace = argv[i];
    else {
      fprintf(stderr, "usage: bench_cachesim TRACE [--reps N] [--ref-accesses N] [--out FILE]\n");
      return 2;
    }
  }
  if (!trace || reps < 1 || reps > 100 || ref_acc < 1000) {
    fprintf(stderr, "usage: bench_cachesim TRACE [--reps 1..100] [--ref-accesses >=1000] [--out FILE]\n");
    return 2;
  }
  fmt_trace_reader *r;
  fmt_error fe;
  char eb[200];
  if (fmt_tr_open(trace, &r, &fe)) return fail(trace, fmt_error_format(&fe, eb, sizeof eb));
  const fmt_trace_header *h = fmt_tr_header(r);
  const fmt_unit_stats *tot = fmt_tr_total_stats(r);
  double A = (double)tot->accesses;

  /* 1. decode only */
  double t_dec = 1e30;
  fmt_decoder *dec = fmt_decoder_create();
  for (int i = 0; i < reps; i++) {
    double t0 = now();
    uint64_t sum = 0;
    for (size_t k = 0; k < fmt_tr_chunk_count(r); k++) {
      fmt_chunk ch;
      if (fmt_tr_decode(r, k, dec, &ch, &fe)) return fail(trace, fmt_error_format(&fe, eb, sizeof eb));
      sum += ch.access_count;
    }
    double t = now() - t0;
    if (t < t_dec) t_dec = t;
    if (sum != tot->accesses) return fail(trace, "decoded count differs from the footer");
  }

  /* 2-3. one config */
  cs_config one;
  if (thesis8(&one, NULL)) return fail("thesis:4096", "preset failed");
  uint64_t m_on, m_off, m_3c, m_fresh;
  double t_fresh = time_run(r, &one, 1, 1, 0, reps, &m_fresh);
  /* From here on every run reuses one decoder, as a sweep's workers do
  ** (and as the decode-only figure does). */
  warm = dec;
  double t_on = time_run(r, &one, 1, 1, 0, reps, &m_on);
  double t_off = time_run(r, &one, 1, 0, 0, reps, &m_off);
  double t_3c = time_run(r, &one, 1, 1, 1, reps, &m_3c);
  if (m_on != m_off || m_on != m_3c || m_on != m_fresh)
    return fail("one config", "analytic and replayed misses differ");
  /* The same config under each policy, analytic off (every level replayed,
  ** so each policy's replay is what is timed). */
  char polrows[2048];
  int pn = 0;
  for (size_t pi = 0; cs_policy_at(pi); pi++) {
    cs_config pc;
    if (thesis8(&pc, cs_policy_at(pi))) return fail("thesis:4096", "preset failed");
    double tp = time_run(r, &pc, 1, 0, 0, reps, NULL);
    pn += snprintf(polrows + pn, sizeof polrows - (size_t)pn,
                   "| one config, thesis:4096 8-way %s, analytic off | %.4f | %.0f M accesses/s | - |\n",
                   cs_policy_name(cs_policy_at(pi)), tp, A / tp / 1e6);
    if (pn >= (int)sizeof polrows) return fail("report", "policy rows too long");
  }

  /* 4. batches of 64 */
  cs_config *batch = calloc(64, sizeof *batch), *mixed = calloc(64, sizeof *mixed);
  cs_config *deep = calloc(64, sizeof *deep);
  const unsigned deep_d = h->depth >= 2 ? h->depth - 1 : 0; /* the deepest internal depth */
  if (!batch || !mixed || !deep || batch64(batch, BATCH_LRU, 0) ||
      batch64(mixed, BATCH_MIXED, 0) || batch64(deep, BATCH_DEEP, deep_d))
    return fail("batch", "could not build the configs");
  uint64_t b_on, b_off, x_on, x_off, y_on, y_off;
  double t_bon = time_run(r, batch, 64, 1, 0, reps, &b_on);
  double t_boff = time_run(r, batch, 64, 0, 0, 1, &b_off);
  double t_xon = time_run(r, mixed, 64, 1, 0, reps, &x_on);
  double t_xoff = time_run(r, mixed, 64, 0, 0, 1, &x_off);
  double t_yon = time_run(r, deep, 64, 1, 0, reps, &y_on);
  double t_yoff = time_run(r, deep, 64, 0, 0, 1, &y_off);
  if (b_on != b_off || x_on != x_off || y_on != y_off)
    return fail("batch", "analytic and replayed misses differ");
  /* 4b. the big batch, with the runner's block and with the small one */
  const unsigned big_d = h->depth >= 3 ? h->depth - 2 : 0;
  cs_config *big = calloc(BIG_BATCH, sizeof *big);
  if (!big || batch_policies(big, big_d)) return fail("batch", "could not build the big batch");
  uint64_t z_auto, z_small;
  const int big_reps = reps > 2 ? 2 : reps;
  double t_zauto = time_run(r, big, BIG_BATCH, 1, 0, big_reps, &z_auto);
  run_block = 65536;
  double t_zsmall = time_run(r, big, BIG_BATCH, 1, 0, big_reps, &z_small);
  run_block = 0;
  if (z_auto != z_small) return fail("batch", "the block size changed the misses");

  /* 5. the exact curve */
  double t_cv = 1e30;
  for (int i = 0; i < reps; i++) {
    cs_curves *cv = NULL;
    cs_diag dg;
    double t0 = now();
    if (cs_curves_trace(r, 1, 0, 0, 1, &cv, &dg)) return fail(trace, dg.msg);
    double t = now() - t0;
    if (t < t_cv) t_cv = t;
    cs_curves_free(cv);
  }

  /* 6. the naive reference on the first ref_acc reads of each (unit, level) */
  size_t nlev = h->depth;
  uint64_t **lv = calloc(nlev, sizeof *lv);
  size_t *ln = calloc(nlev, sizeof *ln);
  if (!lv || !ln) return fail("reference", "out of memory");
  for (size_t d = 0; d < nlev; d++) lv[d] = malloc((size_t)ref_acc * sizeof **lv);
  size_t first, count;
  fmt_tr_unit_chunks(r, 0, &first, &count);
  for (size_t k = first; k < first + count; k++) {
    fmt_chunk ch;
    if (fmt_tr_decode(r, k, dec, &ch, &fe)) return fail(trace, fmt_error_format(&fe, eb, sizeof eb));
    for (uint32_t j = 0; j < ch.access_count; j++) {
      unsigned d = fmt_morton_depth(ch.codes[j]);
      if (ln[d] < (size_t)ref_acc) lv[d][ln[d]++] = ch.codes[j];
    }
  }
  double t_ref = 0;
  uint64_t ref_n = 0;
  for (size_t d = 0; d < nlev; d++) {
    const cs_level_cfg *l = cs_config_level(&one, (unsigned)d);
    ref_counts rc;
    double t0 = now();
    if (ref_level(l, lv[d], ln[d], &rc)) return fail("reference", "ref_level failed");
    t_ref += now() - t0;
    ref_n += ln[d];
  }
  double ref_rate = (double)ref_n / t_ref;

  /* 7. report */
  struct utsname un;
  uname(&un);
  char rep[16384];
  int n = snprintf(rep, sizeof rep,
    "# cachesim speed (issue 4 section 5)\n\n"
    "Made with `build/bin/bench_cachesim %s --reps %d --ref-accesses %ld` on %s %s, "
    "CPU %d at the start and %d at the end.\n"
    "Trace: scene %s, depth %u, %ux%u, tile %u, %u unit(s), %" PRIu64 " node reads "
    "(%.1f MB file).  One thread for every figure; best of %d runs; decode included.\n\n"
    "| figure | time (s) | rate | target |\n|---|---|---|---|\n"
    "| decode only | %.4f | %.0f M accesses/s | - |\n"
    "| one config, fresh decoder (a single cachesim run) | %.4f | %.0f M accesses/s | - |\n"
    "| one config, thesis:4096 8-way LRU, analytic on (default), decoder reused | %.4f | %.0f M accesses/s | >= 200 |\n"
    "| one config, analytic off (every level replayed) | %.4f | %.0f M accesses/s | - |\n"
    "| one config, analytic on, 3C split on | %.4f | %.0f M accesses/s | - |\n"
    "%s"
    "| batch of 64 LRU configs (8 sizes x 1-128 ways), analytic on | %.4f | %.2f G config-accesses/s | >= 5 |\n"
    "| the same 64, analytic off (each cache replayed; 1 run) | %.4f | %.2f G config-accesses/s | - |\n"
    "| batch of 64 mixed configs (8 sizes x 1-8 ways x LRU, SRRIP), analytic on | %.4f | %.2f G config-accesses/s | - |\n"
    "| the same 64, analytic off (1 run) | %.4f | %.2f G config-accesses/s | - |\n"
    "| batch of 64 SRRIP configs that differ only at depth %u (8 sizes x 1-128 ways), analytic on | %.4f | %.2f G config-accesses/s | - |\n"
    "| the same 64, analytic off (1 run) | %.4f | %.2f G config-accesses/s | - |\n"
    "| batch of %d configs that differ only at depth %u (8 sizes x 1-128 ways x 8 policies), best of %d | %.4f | %.2f G config-accesses/s | - |\n"
    "| the same %d with blocks of 65536 reads (the runner's big blocks off) | %.4f | %.2f G config-accesses/s | - |\n"
    "| exact fully associative LRU curve, every level | %.4f | %.1f M accesses/s | >= 30 |\n"
    "| naive reference (tests/refsim.h), first %ld reads per level | %.4f | %.2f M accesses/s | - |\n\n"
    "Replayed one config over the naive reference: %.0fx.  Misses of the one config: %" PRIu64
    " (the same analytic, replayed and with 3C); of the batches: %" PRIu64 ", %" PRIu64
    " and %" PRIu64 "; of the big batch: %" PRIu64 " with either block.\n",
    trace, reps, ref_acc, un.sysname, un.machine, cpu0, sched_getcpu(), h->scene, h->depth, h->width, h->height,
    h->tile, h->units, tot->accesses, (double)fmt_tr_file_size(r) / 1e6, reps,
    t_dec, A / t_dec / 1e6, t_fresh, A / t_fresh / 1e6, t_on, A / t_on / 1e6, t_off, A / t_off / 1e6, t_3c, A / t_3c / 1e6,
    polrows, t_bon, 64 * A / t_bon / 1e9, t_boff, 64 * A / t_boff / 1e9, t_xon, 64 * A / t_xon / 1e9,
    t_xoff, 64 * A / t_xoff / 1e9, deep_d, t_yon, 64 * A / t_yon / 1e9, t_yoff,
    64 * A / t_yoff / 1e9, BIG_BATCH, big_d, big_reps, t_zauto,
    BIG_BATCH * A / t_zauto / 1e9, BIG_BATCH, t_zsmall, BIG_BATCH * A / t_zsmall / 1e9, t_cv,
    A / t_cv / 1e6,
    ref_acc, t_ref, ref_rate / 1e6, (A / t_off) / ref_rate, m_on, b_on, x_on, y_on, z_auto);
  if (n < 0 || n >= (int)sizeof rep) return fail("report", "too long for its buffer");
  fwrite(rep, 1, (size_t)n, stdout);
  if (out) {
    fmt_afile *af;
    if (fmt_afile_open(out, &af, &fe)) return fail(out, fmt_error_format(&fe, eb, sizeof eb));
    fwrite(rep, 1, (size_t)n, fmt_afile_stream(af));
    if (fmt_afile_commit(af, &fe)) return fail(out, fmt_error_format(&fe, eb, sizeof eb));
    fmt_afile_free(af);
  }
  for (size_t d = 0; d < nlev; d++) free(lv[d]);
  free(lv);
  free(ln);
  free(batch);
  free(mixed);
  free(deep);
  free(big);
  fmt_decoder_free(dec);
  fmt_tr_free(r);
  return 0;
}
