/*
** cachesim.c: the command-line cache simulator.
**
**   cachesim TRACE... (--config FILE | --preset NAME | --level SPEC)...
**            [--name NAME] [--format csv|json|table] [-o FILE]
**            [--threads N] [--no-3c] [--no-analytic] [--explain]
**            [--sample R [--sample-exact-below F] [--sample-seed S]]
**   cachesim TRACE... --curve [--line-nodes 1|8] [--max-ways W]
**            [--max-sets-log2 S] [-o FILE]
**   cachesim --policies
**
** Design points come from config files (cachesim/config.md), presets
** (naive, thesis:L) and compact --level specs.  A --level applies to the
** config of the --preset just before it, or, when none came before, to a
** config named "cli" that it creates; --name renames the config just
** made.  Every config is simulated over every trace in one decode pass per
** trace (cs_run_trace).
**
** Output (to stdout, or atomically to -o FILE):
**   csv    long form, one row per (trace, config, unit, level), the
**          columns `trace` and cs_csv_columns() (cs.h); the 3C columns are empty when
**          unknown (--no-3c); `how` says how the row was obtained
**          (cs_how_name) and hit_rate_err is the estimated 1-sigma error
**          of hit_rate for sampled rows (0 for exact ones);
**   json   the same rows, plus the thesis's four outputs per config;
**   table  (default when stdout is a terminal) a small table per trace:
**          OsM reads and hit rate per level for each config, summed over
**          units, and the thesis's outputs.
** --explain writes to stderr how each level of each config was decided.
** --sample R simulates the levels whose footprint is at least F nodes
** (default 65536) on a SHARDS spatial sample of rate R (cachesim/README.md,
** "Sampling"); smaller levels stay exact.
** --curve prints the exact LRU miss curves instead: fully associative at
** every capacity where the misses change, and all-associativity (sets 2^s,
** ways 1..W) when --max-ways W > 0.
**
** Exit status: 0 on success, 1 on a bad input file or a failure, 2 on a
** bad command line.  Every error is one line on stderr naming the problem.
*/
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cs.h"
#include "fmt.h"


static const char *argv0 = "cachesim";

/* The synopsis; with `options`, what each option does and its default
** (--help). */
static void usage(FILE *f, int options) {
  fputs("usage: cachesim TRACE... (--config FILE | --preset NAME | --level SPEC)...\n"
        "                [--name NAME] [--format csv|json|table] [-o FILE]\n"
        "                [--threads N] [--no-3c] [--no-analytic] [--explain]\n"
        "                [--sample R [--sample-exact-below F] [--sample-seed S]]\n"
        "       cachesim TRACE... --curve [--line-nodes 1|8] [--max-ways W]\n"
        "                [--max-sets-log2 S] [-o FILE]\n"
        "       cachesim --policies\n", f);
  if (!options) return;
  fputs("  TRACE         trace written by tracegen; every config runs over each\n"
        "  --config FILE YAML or JSON file of one or many configs (cachesim/config.md)\n"
        "  --preset NAME naive (no cache) or thesis:L (the thesis's caches, L lines\n"
        "                per deep level)\n"
        "  --level SPEC  e.g. 4-9:lines=4096,ways=8,policy=srrip: amends the --preset\n"
        "                just before it, or a new config named cli\n"
        "  --name NAME   rename the config just made\n"
        "  --format F    csv (long form, a row per trace, config, unit and level), json,\n"
        "                or table (default: table on a terminal, csv otherwise)\n"
        "  -o FILE       write there, atomically, instead of to stdout\n"
        "  --threads N   worker threads 1..64 (default: one per CPU); same results\n"
        "  --no-3c       skip the compulsory/capacity/conflict split (faster)\n"
        "  --no-analytic replay every level, even those whose misses are known\n"
        "                without it (a cache that holds the level's footprint, say)\n"
        "  --explain     say on stderr how each level of each config was decided\n"
        "  --sample R    SHARDS spatial sampling at rate R in (0, 1], with the\n"
        "                estimated error in hit_rate_err (default 1: exact)\n"
        "  --sample-exact-below F  levels with a footprint under F nodes stay\n"
        "                exact (default 65536)\n"
        "  --sample-seed S  hash seed of the sample (default 0)\n"
        "  --curve       exact LRU miss curves instead: fully associative at every\n"
        "                capacity, and with --max-ways W > 0 every 2^s sets x 1..W ways\n"
        "  --line-nodes 1|8  nodes per line for --curve (default 1)\n"
        "  --max-ways W  0..64 (default 0: the fully associative curve only)\n"
        "  --max-sets-log2 S  the most sets, 2^S, of the all-associativity curve\n"
        "                (0..24, default 16)\n"
        "  --policies    list the replacement policies and exit\n", f);
}

/* An error line (fmt_cli_fail: one line, whatever the arguments hold),
** then `code`. */
#define die(code, ...) fmt_cli_fail((code), argv0, __VA_ARGS__)

/* A growable list of configs. */
typedef struct clist {
  cs_config *v;
  size_t n, cap;
} clist;

static cs_config *clist_add(clist *l) {
  if (l->n == l->cap) {
    size_t cap = l->cap ? 2 * l->cap : 8;
    cs_config *p = realloc(l->v, cap * sizeof *p);
    if (!p) return NULL;
    l->v = p;
    l->cap = cap;
  }
  return &l->v[l->n++];
}

static int parse_u64(const char *s, uint64_t lo, uint64_t hi, uint64_t *out) {
  char *end;
  errno = 0;
  unsigned long long v = strtoull(s, &end, 10);
  if (errno || end == s || *end || *s == '-' || v < lo || v > hi) return 0;
  *out = v;
  return 1;
}

static double rate(uint64_t hits, uint64_t acc) { return acc ? (double)hits / (double)acc : 0.0; }

static void json_string(FILE *f, const char *s) {
  fputc('"', f);
  for (; *s; s++) {
    unsigned char c = (unsigned char)*s;
    if (c == '"' || c == '\\') fprintf(f, "\\%c", c);
    else if (c < 0x20) fprintf(f, "\\u%04x", c);
    else fputc(c, f);
  }
  fputc('"', f);
}


static void write_csv_rows(FILE *f, const char *trace, const cs_config *cfg, const cs_run *run) {
  for (size_t i = 0; i < cs_run_result_count(run); i++) {
    const cs_result *r = cs_run_result(run, i);
    cs_csv_field(f, trace);
    fputc(',', f);
    cs_csv_row(f, r, cfg[r->config].name);
  }
}

/* The row of config ci summed over units at `level`, or NULL. */
static const cs_result *all_row(const cs_run *run, size_t ci, int level) {
  for (size_t i = 0; i < cs_run_result_count(run); i++) {
    const cs_result *r = cs_run_result(run, i);
    if (r->config == ci && r->unit == CS_UNIT_ALL && r->level == level) return r;
  }
  return NULL;
}

/* The thesis's four outputs of config ci.  cache.l1.hit.rate is the
** private caches' alone: the total row's hits less the shared L2's. */
typedef struct thesis_out {
  uint64_t osm_reads, total_reads;
  double l1_hit_rate, cache_bytes;
} thesis_out;

static thesis_out thesis_of(const cs_run *run, size_t ci) {
  const cs_result *t = all_row(run, ci, CS_LEVEL_TOTAL), *l2 = all_row(run, ci, CS_LEVEL_L2);
  thesis_out o;
  o.osm_reads = t->osm_reads;
  o.total_reads = t->naive_reads;
  o.l1_hit_rate = rate(t->hits - (l2 ? l2->hits : 0), t->accesses);
  o.cache_bytes = t->cache_bytes;
  return o;
}

static void write_json(FILE *f, const char *trace, const cs_config *cfg, size_t n,
                       const cs_run *run, int first) {
  char lb[16];
  fprintf(f, "%s{\"trace\": ", first ? "" : ",\n");
  json_string(f, trace);
  fputs(", \"configs\": [", f);
  for (size_t ci = 0; ci < n; ci++) {
    thesis_out t = thesis_of(run, ci);
    fprintf(f, "%s\n  {\"name\": ", ci ? "," : "");
    json_string(f, cfg[ci].name);
    fprintf(f, ", \"external.mem.read.count\": %" PRIu64 ", \"mem.total.reads\": %" PRIu64
            ", \"cache.l1.hit.rate\": %.6f, \"total.cache.size\": %.1f}",
            t.osm_reads, t.total_reads, t.l1_hit_rate, t.cache_bytes);
  }
  fputs("],\n \"rows\": [", f);
  for (size_t i = 0; i < cs_run_result_count(run); i++) {
    const cs_result *r = cs_run_result(run, i);
    fprintf(f, "%s\n  {\"config\": ", i ? "," : "");
    json_string(f, cfg[r->config].name);
    if (r->unit == CS_UNIT_ALL) fputs(", \"unit\": \"all\"", f);
    else fprintf(f, ", \"unit\": %d", r->unit);
    fprintf(f, ", \"level\": \"%s\", \"accesses\": %" PRIu64 ", \"hits\": %" PRIu64
            ", \"misses\": %" PRIu64, cs_level_name(r->level, lb, sizeof lb), r->accesses,
            r->hits, r->misses);
    if (r->three_c)
      fprintf(f, ", \"compulsory\": %" PRIu64 ", \"capacity\": %" PRId64 ", \"conflict\": %"
              PRId64, r->compulsory, r->capacity, r->conflict);
    else
      fputs(", \"compulsory\": null, \"capacity\": null, \"conflict\": null", f);
    fprintf(f, ", \"hit_rate\": %.6f, \"osm_reads\": %" PRIu64 ", \"naive_reads\": %" PRIu64
            ", \"cache_bytes\": %.1f, \"osm_bytes\": %.1f, \"how\": \"%s\""
            ", \"hit_rate_err\": %.6f}",
            rate(r->hits, r->accesses), r->osm_reads, r->naive_reads, r->cache_bytes,
            r->osm_bytes, cs_how_name(r->how), r->error);
  }
  fputs("]}", f);
}

/* The human table: one line per level, a pair of columns per config. */
static void write_table(FILE *f, const char *trace, const cs_config *cfg, size_t n,
                        const cs_run *run, unsigned depth) {
  fprintf(f, "%s\n%-7s %12s", trace, "level", "reads");
  for (size_t ci = 0; ci < n; ci++) fprintf(f, "  %14.14s %7s", cfg[ci].name, "hit%");
  fputc('\n', f);
  for (int lv = 0; lv < (int)depth + 3; lv++) {
    int level = lv < (int)depth ? lv : lv == (int)depth ? CS_LEVEL_UNIFIED
              : lv == (int)depth + 1 ? CS_LEVEL_L2 : CS_LEVEL_TOTAL;
    const cs_result *first = NULL;
    for (size_t i = 0; i < cs_run_result_count(run) && !first; i++) {
      const cs_result *r = cs_run_result(run, i);
      if (r->unit == CS_UNIT_ALL && r->level == level) first = r;
    }
    if (!first) continue;
    char lb[16];
    fprintf(f, "%-7s %12" PRIu64, cs_level_name(level, lb, sizeof lb), first->accesses);
    for (size_t ci = 0; ci < n; ci++) {
      const cs_result *row = NULL;
      for (size_t i = 0; i < cs_run_result_count(run) && !row; i++) {
        const cs_result *r = cs_run_result(run, i);
        if (r->config == ci && r->unit == CS_UNIT_ALL && r->level == level) row = r;
      }
      if (row && row->how == CS_HOW_SAMPLED)
        fprintf(f, "  %14" PRIu64 " %6.2f%% +-%.2f", row->osm_reads,
                100.0 * rate(row->hits, row->accesses), 100.0 * row->error);
      else if (row) fprintf(f, "  %14" PRIu64 " %6.2f%%", row->osm_reads,
                            100.0 * rate(row->hits, row->accesses));
      else fprintf(f, "  %14s %7s", "-", "-");
    }
    fputc('\n', f);
  }
  fputs("(per config: reads that miss that cache, its hit rate; summed over units;\n"
        " the total counts a read served by either level as a hit)\n", f);
  for (size_t ci = 0; ci < n; ci++) {
    thesis_out t = thesis_of(run, ci);
    fprintf(f, "%s: external.mem.read.count=%" PRIu64 " mem.total.reads=%" PRIu64
            " cache.l1.hit.rate=%.4f total.cache.size=%.1f B\n", cfg[ci].name, t.osm_reads,
            t.total_reads, t.l1_hit_rate, t.cache_bytes);
  }
}

static void write_curves(FILE *f, const char *trace, const cs_curves *cv) {
  for (size_t i = 0; i < cs_curves_count(cv); i++) {
    const cs_fa_curve *fa = cs_curves_fa(cv, i);
    /* The curve is a step function: print it at capacity 1 and wherever it
    ** changes, which is every distance with a reuse, plus one past the
    ** largest (where misses reach the cold misses). */
    uint64_t prev = UINT64_MAX;
    for (uint64_t c = 1; c <= fa->max_dist + 1; c++) {
      if (c > 1 && fa->dist[c - 1] == 0 && c != fa->max_dist + 1) continue;
      uint64_t m = cs_fa_misses(fa, c);
      if (m == prev) continue;
      prev = m;
      cs_csv_field(f, trace);
      fprintf(f, ",%d,%d,%u,fa,1,%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%.6f\n",
              fa->unit, fa->level, fa->line_nodes, c, c, fa->accesses, m,
              fa->accesses ? (double)m / (double)fa->accesses : 0.0);
    }
    const cs_aa_curve *aa = cs_curves_aa(cv, i);
    if (!aa) continue;
    for (unsigned s = 0; s <= aa->max_log2_sets; s++)
      for (unsigned w = 1; w <= aa->max_ways; w++) {
        uint64_t m = aa->misses[s * aa->max_ways + (w - 1)];
        cs_csv_field(f, trace);
        fprintf(f, ",%d,%d,%u,aa,%" PRIu64 ",%u,%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%.6f\n",
                aa->unit, aa->level, aa->line_nodes, (uint64_t)1 << s, w, ((uint64_t)1 << s) * w,
                aa->accesses, m, aa->accesses ? (double)m / (double)aa->accesses : 0.0);
      }
  }
}

/* What main() allocates, freed at exit whatever path it takes (so that
** LeakSanitizer builds see no leak on the error exits either). */
static clist cl;
static const char **traces;
static fmt_trace_reader **readers;
static size_t ntraces;

static void cleanup(void) {
  for (size_t t = 0; readers && t < ntraces; t++) fmt_tr_free(readers[t]);
  free(readers);
  free(cl.v);
  free(traces);
}

int main(int argc, char **argv) {
  const char *out_path = NULL, *format = NULL;
  atexit(cleanup);
  traces = calloc((size_t)argc + 1, sizeof *traces);
  readers = calloc((size_t)argc + 1, sizeof *readers);
  int explain = 0, curve = 0;
  uint64_t line_nodes = 1, max_ways = 0, max_sets_log2 = 16, threads = 0;
  long last_preset = -1;             /* config a --level applies to */
  cs_run_opts opts;
  cs_run_opts_default(&opts);
  cs_diag diag;
  if (!traces || !readers) return die(1, "out of memory");
  /* 1. Parse the command line; configs are built as they come. */
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    const char *v = i + 1 < argc ? argv[i + 1] : NULL;
#define NEED_VALUE() do { if (!v) return die(2, "%s needs a value", a); i++; } while (0)
    if (!strcmp(a, "--help") || !strcmp(a, "-h")) { usage(stdout, 1); return 0; }
    else if (!strcmp(a, "--policies")) {
      for (size_t k = 0; cs_policy_at(k); k++)
        printf("%-8s %s\n", cs_policy_name(cs_policy_at(k)), cs_policy_summary(cs_policy_at(k)));
      return 0;
    } else if (!strcmp(a, "--config")) {
      NEED_VALUE();
      cs_config *v2;
      size_t n2;
      if (cs_config_load(v, &v2, &n2, &diag)) return die(1, "%s", diag.msg);
      for (size_t k = 0; k < n2; k++) {
        cs_config *c = clist_add(&cl);
        if (!c) { free(v2); return die(1, "out of memory"); }
        *c = v2[k];
      }
      free(v2);
      last_preset = -1;
    } else if (!strcmp(a, "--preset")) {
      NEED_VALUE();
      cs_config *c = clist_add(&cl);
      if (!c) return die(1, "out of memory");
      if (cs_preset(v, c, &diag)) return die(2, "--preset %s: %s", v, diag.msg);
      last_preset = (long)cl.n - 1;
    } else if (!strcmp(a, "--level")) {
      NEED_VALUE();
      if (last_preset < 0) {
        cs_config *c = clist_add(&cl);
        if (!c) return die(1, "out of memory");
        cs_config_init(c, "cli");
        last_preset = (long)cl.n - 1;
      }
      if (cs_level_apply(&cl.v[last_preset], v, &diag))
        return die(2, "--level %s: %s", v, diag.msg);
    } else if (!strcmp(a, "--name")) {
      NEED_VALUE();
      if (!cl.n) return die(2, "--name comes after the config it names");
      if (!*v || strlen(v) > CS_NAME_MAX) return die(2, "--name: 1 to %d characters", CS_NAME_MAX);
      snprintf(cl.v[cl.n - 1].name, sizeof cl.v[0].name, "%s", v);
    } else if (!strcmp(a, "--format")) {
      NEED_VALUE();
      if (strcmp(v, "csv") && strcmp(v, "json") && strcmp(v, "table"))
        return die(2, "--format: '%s' is not csv, json or table", v);
      format = v;
    } else if (!strcmp(a, "-o")) {
      NEED_VALUE();
      out_path = v;
    } else if (!strcmp(a, "--threads")) {
      NEED_VALUE();
      if (!parse_u64(v, 1, 64, &threads)) return die(2, "--threads: '%s' is not in 1..64", v);
    } else if (!strcmp(a, "--no-3c")) opts.three_c = 0;
    else if (!strcmp(a, "--no-analytic")) opts.analytic = 0;
    else if (!strcmp(a, "--explain")) explain = 1;
    else if (!strcmp(a, "--curve")) curve = 1;
    else if (!strcmp(a, "--line-nodes")) {
      NEED_VALUE();
      if (!parse_u64(v, 1, 8, &line_nodes) || (line_nodes != 1 && line_nodes != 8))
        return die(2, "--line-nodes: '%s' is not 1 or 8", v);
    } else if (!strcmp(a, "--max-ways")) {
      NEED_VALUE();
      if (!parse_u64(v, 0, 64, &max_ways)) return die(2, "--max-ways: '%s' is not in 0..64", v);
    } else if (!strcmp(a, "--max-sets-log2")) {
      NEED_VALUE();
      if (!parse_u64(v, 0, 24, &max_sets_log2))
        return die(2, "--max-sets-log2: '%s' is not in 0..24", v);
    } else if (!strcmp(a, "--sample")) {
      NEED_VALUE();
      char *end;
      opts.sample = strtod(v, &end);
      if (end == v || *end || !(opts.sample > 0 && opts.sample <= 1))
        return die(2, "--sample: '%s' is not a rate in (0, 1]", v);
    } else if (!strcmp(a, "--sample-exact-below")) {
      NEED_VALUE();
      if (!parse_u64(v, 0, UINT64_MAX, &opts.sample_exact_below))
        return die(2, "--sample-exact-below: '%s' is not a node count", v);
    } else if (!strcmp(a, "--sample-seed")) {
      NEED_VALUE();
      if (!parse_u64(v, 0, UINT64_MAX, &opts.sample_seed))
        return die(2, "--sample-seed: '%s' is not an unsigned integer", v);
    } else if (a[0] == '-' && a[1]) {
      return die(2, "unknown option '%s' (see --help)", a);
    } else {
      traces[ntraces++] = a;
    }
#undef NEED_VALUE
  }
  opts.threads = (unsigned)threads;
  if (argc < 2) { usage(stderr, 0); return 2; }
  if (!ntraces) return die(2, "no TRACE given (see --help)");
  if (!curve && !cl.n) return die(2, "no config: give --config, --preset or --level");
  if (curve && cl.n) return die(2, "--curve takes no config");
  if (!format) format = !out_path && isatty(1) ? "table" : "csv";

  /* 2. Open every trace first, so that a bad one is reported before any
  ** output; then the output (atomically when -o is given). */
  fmt_error fe;
  for (size_t t = 0; t < ntraces; t++)
    if (fmt_tr_open(traces[t], &readers[t], &fe)) {
      char b[200];
      return die(1, "%s: %s", traces[t], fmt_error_format(&fe, b, sizeof b));
    }
  /* Every config must suit every trace's depth before anything is written. */
  for (size_t t = 0; t < ntraces && !curve; t++)
    for (size_t k = 0; k < cl.n; k++)
      if (cs_config_check(&cl.v[k], fmt_tr_header(readers[t])->depth, &diag))
        return die(1, "%s: %s", traces[t], diag.msg);
  fmt_afile *af = NULL;
  FILE *f = stdout;
  if (out_path) {
    if (fmt_afile_open(out_path, &af, &fe)) {
      char b[200];
      return die(1, "%s: %s", out_path, fmt_error_format(&fe, b, sizeof b));
    }
    f = fmt_afile_stream(af);
  }
  if (curve) fputs("trace,unit,level,line_nodes,kind,sets,ways,capacity,accesses,misses,"
                   "miss_rate\n", f);
  else if (!strcmp(format, "csv")) fprintf(f, "trace,%s\n", cs_csv_columns());
  else if (!strcmp(format, "json")) fputs("[", f);

  /* 3. Each trace: open, run (or curve), write. */
  int rc = 0;
  for (size_t t = 0; t < ntraces && !rc; t++) {
    fmt_trace_reader *r = readers[t];
    if (curve) {
      cs_curves *cv = NULL;
      if (cs_curves_trace(r, (uint32_t)line_nodes, (unsigned)max_sets_log2, (unsigned)max_ways,
                          (unsigned)threads, &cv, &diag))
        rc = die(1, "%s: %s", traces[t], diag.msg);
      else
        write_curves(f, traces[t], cv);
      cs_curves_free(cv);
      continue;
    }
    cs_run *run = NULL;
    if (cs_run_trace(r, cl.v, cl.n, &opts, &run, &diag)) {
      rc = die(1, "%s: %s", traces[t], diag.msg);
    } else {
      if (explain)
        for (size_t k = 0; k < cs_run_explain_count(run); k++) {
          const cs_explain *e = cs_run_explain(run, k);
          fprintf(stderr, "explain: %s: config '%s': %s\n", traces[t], cl.v[e->config].name,
                  e->why);
        }
      if (!strcmp(format, "csv")) write_csv_rows(f, traces[t], cl.v, run);
      else if (!strcmp(format, "json")) write_json(f, traces[t], cl.v, cl.n, run, t == 0);
      else write_table(f, traces[t], cl.v, cl.n, run, fmt_tr_header(r)->depth);
    }
    cs_run_free(run);
  }
  if (!rc && !curve && !strcmp(format, "json")) fputs("]\n", f);

  /* 4. Commit, or discard the partial output. */
  if (!rc && af && fmt_afile_commit(af, &fe)) {
    char b[200];
    rc = die(1, "%s: %s", out_path, fmt_error_format(&fe, b, sizeof b));
  }
  if (!rc && !af && (fflush(stdout) || ferror(stdout))) rc = die(1, "stdout: write error");
  fmt_afile_free(af);
  return rc;
}
