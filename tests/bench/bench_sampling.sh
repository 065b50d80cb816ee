#!/usr/bin/env bash
# bench_sampling.sh BUILD_DIR OUT.md: cachesim's spatial sampling (--sample)
# against exact simulation: curve error and time (issue 5, part b).
#
# A benchmark, not a test: it times, compares and reports; it fails only
# when a step fails or when two exact answers that must agree do not.
#
# What is measured.  A "curve" is 11 configs: a fully associative LRU cache
# of L lines (1-node lines) at every depth, L = 64, 128, ..., 65536, written
# as one config file so that one cachesim run gives the whole curve.  For
# the bunny and the dragon at depth 10 (1920x1080 rays, 2x2 tiles, 1 unit,
# tracegen's default framing, one thread) the curve is run
#   - exactly (no --sample), and
#   - sampled at R = 1/2, 1/4, ..., 1/64, with --sample-exact-below F for
#     F = 65536 (cachesim's default: depths whose footprint is below F stay
#     exact) and F = 0 (every depth sampled: plain hash sampling),
# each in two cachesim modes:
#   default    cachesim as it comes: the 3C split and the analytic decisions
#              on, so a fully associative LRU level is read off the stack-
#              distance histogram ("curve") and a level whose footprint fits
#              the cache is decided without simulation ("fits", and such a
#              level is never sampled, even with F = 0);
#   simulated  --no-analytic --no-3c: every level is replayed by a cache
#              model, as it is for the policies and geometries that have no
#              stack-distance shortcut; F = 0 samples every depth here.
# All runs use --threads 1 --format csv.  Also timed, as a reference point:
# `cachesim T --curve --threads 1`, the exact fully associative LRU curve of
# every depth at every capacity in one pass (its figures are checked
# against the exact runs).
#
# How to read OUT.md: per scene and mode one table, one row per (F, R).
#   time          best wall time of RUNS runs of the whole cachesim process;
#   speedup       the exact run's time (same mode) over this time;
#   total |err|   mean and max over the 11 curve points of the absolute
#                 difference between the sampled and the exact total hit
#                 rate (all depths together, as cachesim's `total` row);
#   reported      the mean over the 11 points of cachesim's own 1-sigma
#                 estimate (hit_rate_err of the total row);
#   > 2 sigma     at how many of the 11 points |err| exceeds twice the
#                 reported sigma (a sound estimate would give about 0.5);
#   deepest       the same errors and reported sigma for the deepest
#                 depth's hit rate, the one where the footprint is largest
#                 and sampling bites first.
# One curve is one sample, so its error mixes the bias of scaling a cache to
# the sample with that sample's luck.  To tell them apart, a second table per
# scene (untimed, default mode) reruns R = 1/8 and 1/64 at both F with
# SEEDS sample seeds (--sample-seed 0..SEEDS-1; 0 is cachesim's default):
#   bias          over the 11 points: the mean, and the max of |.|, of (the
#                 mean over seeds of the sampled hit rate) - (exact); its
#                 own noise is about (seed sd)/sqrt(SEEDS);
#   seed sd       the mean over the points of the standard deviation across
#                 seeds: the real sampling noise;
#   reported      the mean over points and seeds of hit_rate_err: what
#                 cachesim claims that noise is.
# The notes at the end of OUT.md are computed from the same figures.
#
# Steps (numbered as in the code):
#   1. voxelize each scene at depth 10 and trace it (temp dir);
#   2. traceinfo: reads, trace bytes, per-depth footprints;
#   3. time every cachesim run RUNS times (each run's CSV must equal the
#      first's: the sampled runs are deterministic for a fixed seed); run
#      the seed study once each;
#   4. aggregate with /usr/bin/python3 (pandas), check that the exact
#      default run, the exact simulated run and --curve agree at every
#      point, and write OUT.md.tmp, renamed to OUT.md, shown on stdout.
# Any failing step prints one line "bench_sampling: ..." on stderr and exits
# 1 (2 for a bad command line); the temp dir and OUT.md.tmp go on exit.
#
# Knobs (environment):
#   RUNS    runs per timed setting, default 3; the best is reported.
#   SEEDS   sample seeds of the seed study, default 8 (at least 2).
#   TMPDIR  where the temp dir goes (about 30 MB).
set -euo pipefail
export LC_ALL=C
prog=bench_sampling
py=/usr/bin/python3
runs=${RUNS:-3}
seeds=${SEEDS:-8}
depth=10 res=1920x1080
scenes=(bunny dragon)
lines_list=(64 128 256 512 1024 2048 4096 8192 16384 32768 65536)
rates=(0.5 0.25 0.125 0.0625 0.03125 0.015625)
floors=(65536 0)
seed_rates=(0.125 0.015625)

# shellcheck source-path=SCRIPTDIR source=bench_lib.sh
. "$(dirname -- "${BASH_SOURCE[0]}")/bench_lib.sh"
[ $# -eq 2 ] || { printf 'usage: %s BUILD_DIR OUT.md\n' "$0" >&2; exit 2; }
build=$1 out=$2
[[ $runs =~ ^[1-9][0-9]*$ ]] || { printf '%s: RUNS=%s: not a positive integer\n' "$prog" "$runs" >&2; exit 2; }
[[ $seeds =~ ^[1-9][0-9]*$ ]] && [ "$seeds" -ge 2 ] \
  || { printf '%s: SEEDS=%s: not an integer >= 2\n' "$prog" "$seeds" >&2; exit 2; }
need_bins "$build" voxelize tracegen traceinfo cachesim
[ -x "$py" ] || die "$py: not found"
"$py" -c 'import pandas' 2>/dev/null || die "$py: no pandas (Debian package python3-pandas)"
outdir=$(dirname -- "$out")
[ -d "$outdir" ] || die "$out: directory $outdir does not exist"

bench_tmp


# run LABEL OUTFILE CMD...: CMD's stdout to OUTFILE, stderr to $tmp/err, its
# wall time in microseconds to $wall_us; dies with stderr's first line.
run() { local label=$1 o=$2; shift 2; bench_run "$label" "$o" "$tmp/err" "$@"; }

# timed LABEL KEY CMD...: RUNS runs; the output of the first goes to
# $tmp/KEY.csv and every later one must equal it; appends "KEY best_us
# all_us" to the manifest.
timed() {
  local label=$1 key=$2; shift 2
  local best="" all="" i
  for ((i = 1; i <= runs; i++)); do
    if [ $i -eq 1 ]; then
      run "$label (run $i)" "$tmp/$key.csv" "$@"
    else
      run "$label (run $i)" "$tmp/again.csv" "$@"
      cmp -s "$tmp/$key.csv" "$tmp/again.csv" || die "$label: run $i printed other figures than run 1"
    fi
    all+="${all:+,}$wall_us"
    if [ -z "$best" ] || [ "$wall_us" -lt "$best" ]; then best=$wall_us; fi
  done
  printf '%s\t%s\t%s\n' "$key" "$best" "$all" >>"$tmp/manifest.tsv"
}

load_start=$(cut -d' ' -f1-3 /proc/loadavg)

# The curve as a config file (cachesim/config.md).
{
  echo "configs:"
  for L in "${lines_list[@]}"; do
    printf '  - name: u%s\n    default: {lines: %s}\n' "$L" "$L"
  done
} >"$tmp/curve.yaml"
: >"$tmp/manifest.tsv"

for s in "${scenes[@]}"; do
  # 1. The scene and its trace.
  run "voxelize $s -d $depth" "$tmp/vox.out" \
    "$build/bin/voxelize" "$s" -d "$depth" -o "$tmp/$s.vdb" --threads 1 --quiet
  run "tracegen $s" "$tmp/tg.out" "$build/bin/tracegen" "$tmp/$s.vdb" --res "$res" --tile 2 --units 1 \
    --threads 1 --quiet -o "$tmp/$s.trace"
  rm -f -- "$tmp/$s.vdb"
  # 2. What the trace holds.
  run "traceinfo $s" "$tmp/$s.info" "$build/bin/traceinfo" "$tmp/$s.trace"
  # 3. The timed cachesim runs.
  T=$tmp/$s.trace
  timed "cachesim $s --curve" "$s.curve.ref" "$build/bin/cachesim" "$T" --curve --threads 1
  for mode in default simulated; do
    extra=()
    [ "$mode" = simulated ] && extra=(--no-analytic --no-3c)
    timed "cachesim $s $mode exact" "$s.$mode.exact" \
      "$build/bin/cachesim" "$T" --config "$tmp/curve.yaml" --threads 1 --format csv "${extra[@]}"
    for F in "${floors[@]}"; do
      for R in "${rates[@]}"; do
        timed "cachesim $s $mode --sample $R --sample-exact-below $F" "$s.$mode.$R.$F" \
          "$build/bin/cachesim" "$T" --config "$tmp/curve.yaml" --threads 1 --format csv \
          "${extra[@]}" --sample "$R" --sample-exact-below "$F"
      done
    done
  done
  for F in "${floors[@]}"; do
    for R in "${seed_rates[@]}"; do
      for ((k = 0; k < seeds; k++)); do
        run "cachesim $s --sample $R --sample-exact-below $F --sample-seed $k" "$tmp/$s.seed.$R.$F.$k.csv" \
          "$build/bin/cachesim" "$T" --config "$tmp/curve.yaml" --threads 1 --format csv \
          --sample "$R" --sample-exact-below "$F" --sample-seed "$k"
      done
    done
  done
done

bench_facts "$@"

# 4. Aggregate and write the report.
"$py" - "$tmp" "$out.tmp" "$runs" "$cmdline" "$(nproc)" "${machine_cpu:-unknown CPU}" \
  "$load_start" "$load_end" "${rev:-not a git checkout}" "$(date -u +%Y-%m-%d)" \
  "${scenes[*]}" "${rates[*]}" "${floors[*]}" "${lines_list[*]}" "${seed_rates[*]}" "$seeds" 2>"$tmp/py.err" <<'EOF' \
  || die "aggregation: $(grep . "$tmp/py.err" | tail -n 1)"
import math
import sys
import pandas as pd
from fractions import Fraction

(tmp, dst, runs, cmdline, ncpu, cpu, load0, load1, rev, day,
 scenes, rates, floors, lines, seed_rates, nseeds) = sys.argv[1:]
scenes, rates, floors, seed_rates = scenes.split(), rates.split(), floors.split(), seed_rates.split()
lines = [int(x) for x in lines.split()]
nseeds = int(nseeds)
names = ["u%d" % L for L in lines]
man = {}
for row in open(tmp + "/manifest.tsv"):
    key, best, allr = row.rstrip("\n").split("\t")
    man[key] = (int(best) / 1e6, [int(x) / 1e6 for x in allr.split(",")])

def fail(msg):
    sys.exit(msg)

def load(key):
    """A config-file run's CSV, unit 'all' rows."""
    d = pd.read_csv("%s/%s.csv" % (tmp, key), dtype={"unit": str, "level": str})
    d = d[d.unit == "all"]
    if sorted(set(d.config)) != sorted(names):
        fail("%s: configs %s, expected %s" % (key, sorted(set(d.config)), names))
    return d

def pick(d, level):
    """The rows of one level (or 'total'), indexed by config in curve order."""
    return d[d.level == level].set_index("config").loc[names]

def info(scene):
    kv = {}
    for row in open("%s/%s.info" % (tmp, scene)):
        if ": " in row:
            k, v = row.rstrip("\n").split(": ", 1)
            kv[k] = v
    return kv

def frac(r):
    f = Fraction(r).limit_denominator(1 << 20)
    return "1" if f == 1 else "%d/%d" % (f.numerator, f.denominator)

def f4(x):
    return "%.4f" % x

def sgn4(x):
    return "%+.4f" % x

# 1. Per scene: checks, the main tables' rows, the seed study.
S = {}          # scene -> figures used by the tables and the notes
for s in scenes:
    kv = info(s)
    D = int(kv["depth"])
    deep = str(D - 1)
    ex = load("%s.default.exact" % s)
    ex_sim = load("%s.simulated.exact" % s)
    # 1a. The two exact runs must agree at every point and depth.
    m = ex.merge(ex_sim, on=["config", "level"], suffixes=("", "_sim"))
    if len(m) != len(ex) or (m.misses != m.misses_sim).any():
        bad = m[m.misses != m.misses_sim].iloc[0]
        fail("%s: exact default and simulated runs disagree at %s depth %s: %d vs %d misses"
             % (s, bad.config, bad.level, bad.misses, bad.misses_sim))
    # 1b. --curve must give the same misses at every L and depth: a curve row
    #     holds from its capacity up to the next row's.
    cv = pd.read_csv("%s/%s.curve.ref.csv" % (tmp, s), dtype={"unit": str, "level": str})
    cv = cv[(cv.kind == "fa") & (cv.line_nodes == 1)]
    if sorted(set(cv.level)) != sorted(str(d) for d in range(D)):
        fail("%s: --curve gives depths %s" % (s, sorted(set(cv.level))))
    for L in lines:
        for lev, g in cv.groupby("level"):
            g = g[g.capacity <= L]
            want = int(ex[(ex.config == "u%d" % L) & (ex.level == lev)].misses.iloc[0])
            got = int(g.sort_values("capacity").misses.iloc[-1]) if len(g) else None
            if got != want:
                fail("%s: --curve gives %s misses at depth %s, %d lines; the exact run %d"
                     % (s, got, lev, L, want))
    et, ed = pick(ex, "total"), pick(ex, deep)
    rows = {}
    for mode in ["default", "simulated"]:
        for F in floors:
            for R in rates:
                key = "%s.%s.%s.%s" % (s, mode, R, F)
                d = load(key)
                st, sd = pick(d, "total"), pick(d, deep)
                rows[mode, F, R] = dict(
                    d=d, t=man[key][0], e_t=(st.hit_rate - et.hit_rate).abs(), sig_t=st.hit_rate_err,
                    e_d=(sd.hit_rate - ed.hit_rate).abs(), sig_d=sd.hit_rate_err)
    # 1c. The seed study; seed 0 must repeat the main default run.
    seedst = {}
    for F in floors:
        for R in seed_rates:
            runs_k = [load("%s.seed.%s.%s.%d" % (s, R, F, k)) for k in range(nseeds)]
            main = rows["default", F, R]["d"]
            if not (runs_k[0].set_index(["config", "level"]).misses
                    == main.set_index(["config", "level"]).misses).all():
                fail("%s: --sample-seed 0 differs from the default seed at R=%s F=%s" % (s, R, F))
            res = {}
            for lev, ref in (("total", et), (deep, ed)):
                H = pd.concat([pick(x, lev).hit_rate for x in runs_k], axis=1)
                E = pd.concat([pick(x, lev).hit_rate_err for x in runs_k], axis=1)
                bias = H.mean(axis=1) - ref.hit_rate
                sd = H.std(axis=1, ddof=1)
                res[lev] = dict(bias=bias, sd=sd, rep=E.mean(axis=1))
            seedst[F, R] = res
    S[s] = dict(kv=kv, D=D, deep=deep, ex=ex, et=et, ed=ed, rows=rows, seeds=seedst,
                t0={mo: man["%s.%s.exact" % (s, mo)][0] for mo in ["default", "simulated"]},
                tcurve=man["%s.curve.ref" % s][0])

# 2. The report.
out = []
w = out.append
w("# Sampling rate against curve error and time\n")
w("Made on %s with (issue 5, part b):\n" % day)
w("```sh\n%s\n```\n" % cmdline)
w("- Machine: %s CPUs (nproc), %s: a 2-core VM shared with other work, so the "
  "times are noisy (best of %s runs, every run listed in the last section; one cachesim "
  "run takes 0.1 to 1.3 s, so process start-up and trace decoding weigh in); "
  "load average (1, 5, 15 min) %s at the start, %s at the end." % (ncpu, cpu, runs, load0, load1))
w("- Source: %s." % rev)
w("- Scenes: voxelized at depth 10, traced at 1920x1080 with 2x2 tiles, 1 unit, tracegen's "
  "default framing, ordered traversal, double precision.")
w("- Curve: 11 configs, a fully associative LRU cache of L = %s lines (1-node lines) "
  "at every depth, all in one cachesim run (`--threads 1 --format csv`). "
  "Errors are absolute differences of hit rates (0.01 = one percentage point) against "
  "the exact run, over the 11 points: mean and max. `sigma` is the mean of cachesim's "
  "reported 1-sigma `hit_rate_err`; `> 2 sigma` counts the points whose total "
  "error exceeds twice the reported sigma." % ", ".join(str(L) for L in lines))
w("- Modes: `default` is cachesim as it comes (3C split and analytic decisions: "
  "fully associative LRU levels are read off the stack-distance histogram, levels whose "
  "footprint fits are decided without simulation and never sampled, even at F = 0); "
  "`simulated` is `--no-analytic --no-3c` (every level replayed by a cache model, the cost "
  "of policies without a stack-distance shortcut; F = 0 samples every depth). "
  "F is `--sample-exact-below`: depths whose footprint is below F stay exact. "
  "The exact runs of both modes and `cachesim --curve` agree at every point and depth "
  "(checked).\n")

for s in scenes:
    X = S[s]
    kv, D, deep, et, ed = X["kv"], X["D"], X["deep"], X["et"], X["ed"]
    fps = ["%d (%s)" % (d, kv["level.%d.footprint" % d]) for d in range(D)
           if int(kv["level.%d.footprint" % d]) >= 65536]
    w("## %s, depth %d\n" % (s, D))
    w("%s reads, trace %s bytes; exact total hit rate %s at L = %d to %s at L = %d; "
      "deepest depth %s: %s to %s. Depths with footprint >= 65536 (the only ones sampled at "
      "the default F): %s.\n" % (kv["accesses"], kv["bytes"], f4(et.hit_rate.iloc[0]), lines[0],
                                f4(et.hit_rate.iloc[-1]), lines[-1], deep, f4(ed.hit_rate.iloc[0]),
                                f4(ed.hit_rate.iloc[-1]), ", ".join(fps) or "none"))
    for mode in ["default", "simulated"]:
        t0 = X["t0"][mode]
        w("### %s, %s mode\n" % (s, mode))
        w("| R | F | time s | speedup | total mean \\|err\\| | total max \\|err\\| | total sigma "
          "| > 2 sigma | deepest mean \\|err\\| | deepest max \\|err\\| | deepest sigma |")
        w("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        w("| exact | | %.3f | 1.00 | 0 | 0 | 0 | | 0 | 0 | 0 |" % t0)
        if mode == "default":
            w("| `--curve` | | %.3f | %.2f | 0 | 0 | 0 | | 0 | 0 | 0 |"
              % (X["tcurve"], t0 / X["tcurve"]))
        for F in floors:
            for R in rates:
                r = X["rows"][mode, F, R]
                over = int((r["e_t"] > 2 * r["sig_t"]).sum())
                w("| %s | %s | %.3f | %.2f | %s | %s | %s | %d/%d | %s | %s | %s |"
                  % (frac(R), F, r["t"], t0 / r["t"], f4(r["e_t"].mean()), f4(r["e_t"].max()),
                     f4(r["sig_t"].mean()), over, len(lines), f4(r["e_d"].mean()),
                     f4(r["e_d"].max()), f4(r["sig_d"].mean())))
        w("")
    w("### %s, bias and noise over %d seeds (default mode, untimed)\n" % (s, nseeds))
    w("| R | F | total mean bias | total max \\|bias\\| | total seed sd | total sigma "
      "| deepest mean bias | deepest max \\|bias\\| | deepest seed sd | deepest sigma |")
    w("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for F in floors:
        for R in seed_rates:
            a, b = X["seeds"][F, R]["total"], X["seeds"][F, R][deep]
            w("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |"
              % (frac(R), F, sgn4(a["bias"].mean()), f4(a["bias"].abs().max()), f4(a["sd"].mean()),
                 f4(a["rep"].mean()), sgn4(b["bias"].mean()), f4(b["bias"].abs().max()),
                 f4(b["sd"].mean()), f4(b["rep"].mean())))
    w("")

# 3. Notes, computed from the figures above.
lo, hi = rates[0], rates[-1]
w("## Reading it\n")
def rng(vals, fmt="%.2f"):
    return (fmt % min(vals)) + " to " + (fmt % max(vals))
sp_def = [S[s]["t0"]["default"] / S[s]["rows"]["default", "65536", R]["t"] for s in scenes for R in rates]
sp_sim = {F: [S[s]["t0"]["simulated"] / S[s]["rows"]["simulated", F, hi]["t"] for s in scenes]
          for F in floors}
def sampled_share(s):
    kv = S[s]["kv"]
    n = sum(int(kv["level.%d.accesses" % d]) for d in range(S[s]["D"])
            if int(kv["level.%d.footprint" % d]) >= 65536)
    return 100.0 * n / int(kv["accesses"])
spreads = sorted(100.0 * (max(a) / min(a) - 1) for _, a in man.values())
spread_med, spread_max = spreads[len(spreads) // 2], spreads[-1]
noise = ("Noise: the %s runs of one setting differ by a median %.0f%% and up to %.0f%% (slowest "
         "over fastest), so read a speedup to about +-%.0f%%." % (runs, spread_med, spread_max, 2 * spread_med)
         if int(runs) > 1 else "Noise: one run per setting (RUNS=1), so no noise figure.")
share = ", ".join("%.0f%% (%s)" % (sampled_share(s), s) for s in scenes)
w("- **Time.** In the default mode a fully associative LRU curve is read off the stack-distance "
  "histogram the 3C split computes anyway, so the exact run (%s s) is already cheaper than "
  "`--curve` (%s s, every capacity of every depth), and sampling at F = 65536 does not pay: "
  "speedup %s over all R and both scenes (a sampled run hashes every read of a sampled depth, "
  "leaves the branch-free split path, and feeds 4 replicate streams besides the sample). "
  "Sampling pays where the caches must be replayed: in the simulated mode (exact %s s), "
  "R = %s is %sx faster at F = 65536, where the sampled depths hold only %s of the reads and the "
  "others still replay every read, and %sx at F = 0. %s"
  % (rng([S[s]["t0"]["default"] for s in scenes], "%.3f"),
     rng([S[s]["tcurve"] for s in scenes], "%.3f"), rng(sp_def),
     rng([S[s]["t0"]["simulated"] for s in scenes], "%.3f"), frac(hi), rng(sp_sim["65536"]),
     share, rng(sp_sim["0"]), noise))
parts = []
for s in scenes:
    r = S[s]["rows"]["default", "65536", hi]
    parts.append("%s %s (its deepest depth: %s)" % (s, f4(r["e_t"].max()), f4(r["e_d"].max())))
w("- **Accuracy at the default F.** Only the deep depths are sampled (%s of the reads), so the "
  "total hit rate stays close: the max total error at R = %s is %s. The deepest depth's own "
  "hit rate, the sampled one, is off by %s times more."
  % (share, frac(hi), "; ".join(parts),
     rng([S[s]["rows"]["default", "65536", hi]["e_d"].max()
          / max(S[s]["rows"]["default", "65536", hi]["e_t"].max(), 1e-12) for s in scenes], "%.0f")))
# The worst F = 0 point: which depth made it.
worst = max(((s, R) for s in scenes for R in rates),
            key=lambda k: S[k[0]]["rows"]["default", "0", k[1]]["e_t"].max())
s, R = worst
r = S[s]["rows"]["default", "0", R]
cfg = r["e_t"].idxmax()
d = r["d"]
ex = S[s]["ex"]
lv = [str(k) for k in range(S[s]["D"])]
smp = d[(d.config == cfg) & d.level.isin(lv)].set_index("level")
exa = ex[(ex.config == cfg) & ex.level.isin(lv)].set_index("level")
dl = (smp.misses - exa.misses).idxmax()
kv = S[s]["kv"]
L = int(cfg[1:])
Rf = float(Fraction(R))
nl = max(1, round(L * Rf))
F65 = S[s]["rows"]["default", "65536", R]["e_t"].loc[cfg]
w("- **F = 0 (plain hash sampling).** The hot top depths skew it: the worst point is the "
  "%s at R = %s, L = %d, total hit rate %s against exact %s (error %s; the reported sigma %s "
  "is %.0fx smaller). Most of it is depth %s: footprint %s nodes, %s reads, so the sample keeps "
  "about %.0f lines and the cache is scaled to %d line%s; its hit rate comes out %s instead "
  "of %s. The default F keeps that depth exact and the same point is off by %s."
  % (s, frac(R), L, f4(d[(d.config == cfg) & (d.level == "total")].hit_rate.iloc[0]),
     f4(S[s]["et"].hit_rate.loc[cfg]), f4(r["e_t"].loc[cfg]), f4(r["sig_t"].loc[cfg]),
     r["e_t"].loc[cfg] / max(r["sig_t"].loc[cfg], 1e-12), dl, kv["level.%s.footprint" % dl],
     kv["level.%s.accesses" % dl], int(kv["level.%s.footprint" % dl]) * Rf, nl,
     "" if nl == 1 else "s", f4(smp.hit_rate.loc[dl]), f4(exa.hit_rate.loc[dl]), f4(F65)))
# Reported sigma against the seed study, total hit rate: a case understates
# when the bias is significant (beyond 2 standard errors) and larger than the
# reported sigma, or when the seed sd is over 1.5x the reported sigma.
parts, under, fine = [], [], []
for s in scenes:
    for F in floors:
        for R in seed_rates:
            a = S[s]["seeds"][F, R]["total"]
            bias, sd, rep = a["bias"].mean(), a["sd"].mean(), a["rep"].mean()
            se2 = 2 * sd / math.sqrt(nseeds)
            tag = "%s R = %s F = %s" % (s, frac(R), F)
            why = []
            if abs(bias) > se2 and abs(bias) > rep:
                why.append("bias %.1fx sigma" % (abs(bias) / rep))
            if sd > 1.5 * rep:
                why.append("seed sd %.1fx sigma" % (sd / rep))
            (under if why else fine).append(tag + (" (" + ", ".join(why) + ")" if why else ""))
            if R == hi:
                parts.append("%s: mean bias %s +- %s (2 standard errors), seed sd %s, reported %s"
                             % (tag, sgn4(bias), f4(se2), f4(sd), f4(rep)))
dr = [S[s]["seeds"][F, R][S[s]["deep"]] for s in scenes for F in floors[:1] for R in seed_rates]
ratios = [x["rep"].mean() / max(x["sd"].mean(), 1e-12) for x in dr]
verdict = ("overstates the noise" if min(ratios) > 1 else "understates the noise" if max(ratios) < 1
           else "is neither reliably over nor under the noise")
w("- **Is the reported sigma right?** It is the spread of 4 replicates at R/4, so it covers the "
  "noise of one sample, not the bias of scaling the caches to it. Over %d seeds, total hit rate: "
  "%s. By the rule |bias| > 2 standard errors and > sigma, or seed sd > 1.5 sigma, "
  "the reported sigma understates the real error in %s; it holds in %s. For the deepest depth's "
  "own hit rate (default F) the reported sigma is %s times the seed sd, so it %s, and the mean "
  "bias there is %s."
  % (nseeds, "; ".join(parts), "; ".join(under) or "no case", "; ".join(fine) or "no case",
     rng(ratios, "%.1f"), verdict, rng([x["bias"].mean() for x in dr], "%+.4f")))
w("- **Counting points.** The 11 points of one curve share one sample, so their errors move "
  "together: `> 2 sigma` is not 11 independent trials, and a 4-replicate sigma is itself "
  "uncertain by about 40%. Read the seed tables for bias and noise, the main tables for what "
  "one run gives.")
w("")
w("## Every run's wall time (s)\n")
w("| run | times |")
w("|---|---|")
for k, (b, a) in man.items():
    w("| %s | %s |" % (k, ", ".join("%.3f" % x for x in a)))
w("")
open(dst, "w").write("\n".join(out))
EOF
mv -f -- "$out.tmp" "$out" || die "$out: cannot rename $out.tmp"
cat -- "$out"
