#!/usr/bin/env bash
# bench_depth.sh BUILD_DIR OUT.md: octree depth against time and trace size
# (issue 5, part c).
#
# A benchmark, not a test: it times, measures and reports; it fails only
# when a step fails or when repeated runs disagree on what they computed.
#
# What is measured.  The bunny is voxelized at depths 5..12 (the whole
# bunny fills the root cube at every depth, so each depth doubles the
# resolution and about quadruples the surface voxels).  At each depth:
#   voxelize      `voxelize bunny -d D --threads 1 --quiet`: best wall time
#                 of RUNS runs and its peak resident memory; the scene file's
#                 size in bytes; the voxel and internal-node counts (from
#                 tracegen's `scene:` line);
#   tracegen      1920x1080 rays, 2x2 tiles, 1 unit, default framing, ordered
#                 traversal, double precision, `--threads 1 -o T.trace`: best
#                 wall time of the process (it reads the VDB and builds the
#                 SVO first), tracegen's own render_s of that run (tracing
#                 and encoding the trace), peak memory;
#   trace         from traceinfo: reads (`accesses:`), file bytes, bytes per
#                 read;
#   cachesim      `cachesim T --preset thesis:4096 --threads 1 --format csv`:
#                 best wall time, the total hit rate and OsM reads (unit
#                 `all`), and how many depths' caches hold their whole
#                 footprint (`how` = fits: decided from the trace footer,
#                 not simulated).
# Every run of a setting must print the same figures (and tracegen the
# same trace) as the first.
#
# How to read OUT.md: one row per depth; the "x" columns are the ratio to
# the previous depth's figure, so 4.0 is the surface-area growth, 8.0 the
# volume growth.  Times are wall seconds on a shared 2-core VM: noisy, best
# of RUNS.  The notes at the end are computed from the table.
#
# Steps (numbered as in the code):
#   1. voxelize (RUNS runs), size and time the scene;
#   2. tracegen (RUNS runs), compare traces, traceinfo;
#   3. cachesim (RUNS runs);
#   4. if the voxelize run of this depth took over STOP_S seconds, stop
#      (the report says so); else the next depth;
#   5. the report, OUT.md.tmp renamed to OUT.md, shown on stdout.
# Any failing step prints one line "bench_depth: ..." on stderr and exits 1
# (2 for a bad command line); the temp dir and OUT.md.tmp go on exit.
#
# Knobs (environment):
#   RUNS    runs per timed setting, default 3; the best is reported.
#   DEPTHS  the depths, default "5 6 7 8 9 10 11 12" (each 1..21).
#   STOP_S  skip the depths after one whose voxelize took longer than this,
#           default 60.
#   TMPDIR  where the temp dir goes (about 200 MB at depth 12: the scene of
#           the current depth and its trace).
set -euo pipefail
export LC_ALL=C
prog=bench_depth
py=/usr/bin/python3
timebin=/usr/bin/time
runs=${RUNS:-3}
depths=${DEPTHS:-5 6 7 8 9 10 11 12}
stop_s=${STOP_S:-60}
res=1920x1080

# shellcheck source-path=SCRIPTDIR source=bench_lib.sh
. "$(dirname -- "${BASH_SOURCE[0]}")/bench_lib.sh"
usage_err() { printf '%s: %s\n' "$prog" "$*" >&2; exit 2; }
[ $# -eq 2 ] || { printf 'usage: %s BUILD_DIR OUT.md\n' "$0" >&2; exit 2; }
build=$1 out=$2
[[ $runs =~ ^[1-9][0-9]*$ ]] || usage_err "RUNS=$runs: not a positive integer"
[[ $stop_s =~ ^[1-9][0-9]*$ ]] || usage_err "STOP_S=$stop_s: not a positive integer"
read -r -a depth_list <<<"$depths"
[ ${#depth_list[@]} -gt 0 ] || usage_err "DEPTHS is empty"
for d in "${depth_list[@]}"; do
  [[ $d =~ ^[1-9][0-9]*$ ]] && [ "$d" -le 21 ] || usage_err "DEPTHS: '$d' is not a depth in 1..21"
done
need_bins "$build" voxelize tracegen traceinfo cachesim
[ -x "$py" ] || die "$py: not found"
"$py" -c 'import pandas' 2>/dev/null || die "$py: no pandas (Debian package python3-pandas)"
[ -x "$timebin" ] || die "$timebin: not found (Debian package time)"
outdir=$(dirname -- "$out")
[ -d "$outdir" ] || die "$out: directory $outdir does not exist"

bench_tmp


# run LABEL OUTFILE CMD...: CMD's stdout to OUTFILE, stderr to $tmp/err, its
# wall time in microseconds to $wall_us, its peak RSS in KiB to $rss_kb
# (from /usr/bin/time); dies with stderr's first line if CMD fails.
run() { local label=$1 o=$2; shift 2; BENCH_RSS=$timebin bench_run "$label" "$o" "$tmp/err" "$@"; }

# field FILE KEY LABEL: the value after "KEY: " on the first such line.
field() {
  local v
  v=$(sed -n "s/^$2: *//p" "$1" | head -n 1)
  [ -n "$v" ] || die "$3 printed no '$2:' line"
  echo "$v"
}
num() { [[ $1 =~ ^[0-9]+(\.[0-9]+)?$ ]] || die "$2: '$1' is not a number"; echo "$1"; }

load_start=$(cut -d' ' -f1-3 /proc/loadavg)
printf 'depth\tvox_s\tvox_rss_kb\tscene_bytes\tvoxels\tnodes\ttg_s\trender_s\tsvo_build_s\ttg_rss_kb\trays\thits\treads\ttrace_bytes\tbytes_per_read\tcs_s\tcs_rss_kb\thit_rate\tosm_reads\tfits\tvox_all\ttg_all\tcs_all\n' \
  >"$tmp/rows.tsv"
stopped=""
for D in "${depth_list[@]}"; do
  if [ -n "$stopped" ]; then
    stopped+=" $D"
    continue
  fi
  S=$tmp/bunny$D.vdb T=$tmp/bunny$D.trace
  # 1. voxelize.
  best="" all="" vrss=0
  for ((i = 1; i <= runs; i++)); do
    rm -f -- "$S"
    run "voxelize bunny -d $D (run $i)" "$tmp/vox.out" \
      "$build/bin/voxelize" bunny -d "$D" -o "$S" --threads 1 --quiet
    [ -s "$S" ] || die "voxelize bunny -d $D wrote no scene"
    all+="${all:+, }$(us_s "$wall_us")"
    if [ -z "$best" ] || [ "$wall_us" -lt "$best" ]; then best=$wall_us; fi
    [ "$rss_kb" -gt "$vrss" ] && vrss=$rss_kb
  done
  vox_us=$best vox_all=$all
  scene_bytes=$(stat -c %s -- "$S")
  # 2. tracegen.
  best="" all="" trss=0 first=""
  for ((i = 1; i <= runs; i++)); do
    label="tracegen depth $D (run $i)"
    run "$label" "$tmp/tg.out" "$build/bin/tracegen" "$S" --res "$res" --tile 2 --units 1 \
      --threads 1 -o "$T"
    # The figures that must repeat: everything but the timings.
    grep -v -e '^render_s:' -e '^mrays_per_s:' -e '^svo_build_s:' "$tmp/tg.out" >"$tmp/tg.fig"
    if [ -z "$first" ]; then
      first=1
      cp -- "$tmp/tg.fig" "$tmp/tg.fig1"
      cp -- "$T" "$tmp/first.trace"
    else
      cmp -s "$tmp/tg.fig" "$tmp/tg.fig1" || die "$label printed other figures than run 1"
      cmp -s "$T" "$tmp/first.trace" || die "$label wrote another trace than run 1"
    fi
    all+="${all:+, }$(us_s "$wall_us")"
    if [ -z "$best" ] || [ "$wall_us" -lt "$best" ]; then
      best=$wall_us
      render_s=$(num "$(field "$tmp/tg.out" render_s "$label")" "$label render_s")
      build_s=$(num "$(field "$tmp/tg.out" svo_build_s "$label")" "$label svo_build_s")
    fi
    [ "$rss_kb" -gt "$trss" ] && trss=$rss_kb
  done
  rm -f -- "$tmp/first.trace" "$S"
  tg_us=$best tg_all=$all
  scene_line=$(field "$tmp/tg.out" scene tracegen)
  voxels=$(sed -n 's/.* \([0-9][0-9]*\) voxels.*/\1/p' <<<"$scene_line")
  nodes=$(sed -n 's/.* \([0-9][0-9]*\) internal nodes.*/\1/p' <<<"$scene_line")
  [ -n "$voxels" ] && [ -n "$nodes" ] || die "tracegen: cannot read voxels and nodes from 'scene: $scene_line'"
  rays=$(num "$(field "$tmp/tg.out" rays tracegen)" "tracegen rays")
  hits=$(num "$(field "$tmp/tg.out" hits tracegen)" "tracegen hits")
  run "traceinfo depth $D" "$tmp/ti.out" "$build/bin/traceinfo" "$T"
  [ "$(field "$tmp/ti.out" verified traceinfo)" = yes ] || die "traceinfo: the depth $D trace does not verify"
  reads=$(num "$(field "$tmp/ti.out" accesses traceinfo)" "traceinfo accesses")
  tbytes=$(num "$(field "$tmp/ti.out" bytes traceinfo)" "traceinfo bytes")
  bpr=$(num "$(field "$tmp/ti.out" bytes_per_access traceinfo)" "traceinfo bytes_per_access")
  [ "$(field "$tmp/ti.out" depth traceinfo)" = "$D" ] || die "traceinfo: the trace's depth is not $D"
  tgreads=$(num "$(field "$tmp/tg.out" reads tracegen)" "tracegen reads")
  [ "$tgreads" = "$reads" ] || die "depth $D: tracegen counted $tgreads reads, traceinfo $reads"
  # 3. cachesim.
  best="" all="" crss=0 first=""
  for ((i = 1; i <= runs; i++)); do
    label="cachesim depth $D --preset thesis:4096 (run $i)"
    run "$label" "$tmp/cs.csv" "$build/bin/cachesim" "$T" --preset thesis:4096 --threads 1 --format csv
    if [ -z "$first" ]; then
      first=1
      cp -- "$tmp/cs.csv" "$tmp/cs1.csv"
    else
      cmp -s "$tmp/cs.csv" "$tmp/cs1.csv" || die "$label printed other figures than run 1"
    fi
    all+="${all:+, }$(us_s "$wall_us")"
    if [ -z "$best" ] || [ "$wall_us" -lt "$best" ]; then best=$wall_us; fi
    [ "$rss_kb" -gt "$crss" ] && crss=$rss_kb
  done
  cs_us=$best cs_all=$all
  # The total row of unit "all": columns by the header's names.
  tot=$("$py" -c '
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["unit"] == "all"]
tot = [r for r in rows if r["level"] == "total"]
if len(tot) != 1:
    sys.exit("%d total rows" % len(tot))
fits = sum(1 for r in rows if r["level"] != "total" and r["how"] == "fits")
print(tot[0]["hit_rate"], tot[0]["osm_reads"], fits)' "$tmp/cs1.csv" 2>"$tmp/py.err") \
    || die "cachesim depth $D: $(grep . "$tmp/py.err" | tail -n 1)"
  read -r hit_rate osm fits <<<"$tot"
  rm -f -- "$T"
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' \
    "$D" "$(us_s "$vox_us")" "$vrss" "$scene_bytes" "$voxels" "$nodes" "$(us_s "$tg_us")" "$render_s" \
    "$build_s" "$trss" "$rays" "$hits" "$reads" "$tbytes" "$bpr" "$(us_s "$cs_us")" "$crss" "$hit_rate" \
    "$osm" "$fits" "$vox_all" "$tg_all" "$cs_all" >>"$tmp/rows.tsv"
  # 4. Stop after a depth whose voxelize was too slow.
  if [ "$vox_us" -gt $((stop_s * 1000000)) ]; then stopped="after $D:"; fi
done

bench_facts "$@"

# 5. The report.
"$py" - "$tmp/rows.tsv" "$out.tmp" "$runs" "$cmdline" "$(nproc)" "${machine_cpu:-unknown CPU}" \
  "${mem_gib:-?}" "$load_start" "$load_end" "${rev:-not a git checkout}" "$(date -u +%Y-%m-%d)" \
  "$stop_s" "$stopped" "$res" 2>"$tmp/py.err" <<'EOF' || die "report: $(grep . "$tmp/py.err" | tail -n 1)"
import sys
import pandas as pd

(rows, dst, runs, cmdline, ncpu, cpu, mem, load0, load1, rev, day, stop_s, stopped, res) = sys.argv[1:]
t = pd.read_csv(rows, sep="\t")
if len(t) == 0:
    sys.exit("no depth was measured")
out = []
w = out.append

def mb(b):
    return "%.2f" % (b / 1e6)

def x(col, i, fmt="%.1f"):
    return "" if i == 0 else fmt % (t[col].iloc[i] / t[col].iloc[i - 1])

w("# Depth against time and trace size\n")
w("Made on %s with (issue 5, part c):\n" % day)
w("```sh\n%s\n```\n" % cmdline)
w("- Machine: %s CPUs (nproc), %s, %s GiB: a 2-core VM shared with other work, so the times "
  "are noisy (best of %s runs, every run listed in the last section); load average "
  "(1, 5, 15 min) %s at the start, %s at the end." % (ncpu, cpu, mem, runs, load0, load1))
w("- Source: %s." % rev)
w("- Scene: the bunny (bunny00.off), `voxelize bunny -d D --threads 1`; rays: %s, 2x2 tiles, "
  "1 unit, tracegen's default framing, ordered traversal, double precision, `--threads 1 -o`; "
  "cache: `cachesim --preset thesis:4096 --threads 1` (depth 0 one line, depths 1-3 8, 64 and "
  "512 lines, deeper depths 4096 lines, all fully associative LRU)." % res)
w("- Times are process wall seconds; `render` is tracegen's own render_s (tracing and encoding "
  "the trace, without reading the VDB or building the SVO); `x` is the ratio to the row above; "
  "memory is peak resident (MB = 10^6 bytes).\n")
w("| depth | voxels | x | internal nodes | voxelize s | x | voxelize MB | scene MB | x "
  "| tracegen s | render s | tracegen MB | reads | x | trace bytes | x | bytes/read "
  "| cachesim s | depths that fit | hit rate | OsM reads |")
w("|" + "---:|" * 21)
for i in range(len(t)):
    r = t.iloc[i]
    w("| %d | %d | %s | %d | %.3f | %s | %.0f | %s | %s | %.3f | %.3f | %.0f | %d | %s | %d | %s "
      "| %.4f | %.3f | %d of %d | %.4f | %d |"
      % (r.depth, r.voxels, x("voxels", i), r.nodes, r.vox_s, x("vox_s", i), r.vox_rss_kb * 1.024e-3,
         mb(r.scene_bytes), x("scene_bytes", i), r.tg_s, r.render_s, r.tg_rss_kb * 1.024e-3, r.reads,
         x("reads", i, "%.2f"), r.trace_bytes, x("trace_bytes", i, "%.2f"), r.bytes_per_read,
         r.cs_s, r.fits, r.depth, r.hit_rate, r.osm_reads))
w("")

# Notes, computed from the table.
a, z = t.iloc[0], t.iloc[-1]
n = len(t) - 1
g = lambda col: (z[col] / a[col]) ** (1.0 / n) if n else 1.0
w("## Reading it\n")
skipped = stopped.split()[2:]
if stopped and skipped:
    w("- **Stopped early.** Voxelizing depth %s took over STOP_S = %s s, so %s not run."
      % (stopped.split()[1].rstrip(":"), stop_s,
         ("depth %s was" % skipped[0]) if len(skipped) == 1 else ("depths %s were" % ", ".join(skipped))))
elif stopped:
    w("- **The last depth is slow.** Voxelizing depth %d took %.1f s, over STOP_S = %s s; a "
      "deeper one would have been skipped." % (z.depth, z.vox_s, stop_s))
else:
    w("- **Every depth ran.** Depth %d voxelizes in %.1f s at %.0f MB peak, under STOP_S = %s s "
      "and the machine's %s GiB, so the table does not stop early."
      % (z.depth, z.vox_s, z.vox_rss_kb * 1.024e-3, stop_s, mem))
w("- **The scene grows with the surface.** From depth %d to %d the voxels grow %.2fx per depth "
  "(the surface's 4x) and the scene file %.2fx, to %s MB. Voxelize time has a floor of about "
  "%.2f s that does not grow with the depth, then grows to %.1f s (%s at the last step), "
  "peak memory to %.0f MB."
  % (a.depth, z.depth, g("voxels"), g("scene_bytes"), mb(z.scene_bytes), t.vox_s.min(), z.vox_s,
     x("vox_s", len(t) - 1, "%.1fx") or "n/a", z.vox_rss_kb * 1.024e-3))
w("- **The trace grows %s than the scene.** The same %d rays read %d nodes at "
  "depth %d and %d at depth %d (%.3fx per depth), and the trace file grows from %d to %d bytes "
  "(%.2fx per depth, against the scene's %.2fx), %.4f to %.4f bytes per read."
  % ("more slowly" if g("trace_bytes") < g("scene_bytes") else "no more slowly",
     a.rays, a.reads, a.depth, z.reads, z.depth, g("reads"), a.trace_bytes, z.trace_bytes,
     g("trace_bytes"), g("scene_bytes"), a.bytes_per_read, z.bytes_per_read))
w("- **Where tracegen's time goes.** render_s goes from %.3f s to %.3f s while the process wall "
  "goes from %.3f s to %.3f s: at depth %d, %.0f%% of tracegen's wall is outside render_s "
  "(start-up, reading the VDB, building the SVO: %.3f s of it), and peak memory is %.0f MB."
  % (a.render_s, z.render_s, a.tg_s, z.tg_s, z.depth, 100.0 * (z.tg_s - z.render_s) / z.tg_s,
     z.svo_build_s, z.tg_rss_kb * 1.024e-3))
w("- **cachesim.** Its time goes from %.3f s to %.3f s. At depth %d, %d of the %d depths fit their "
  "thesis:4096 cache and are decided from the trace footer; at depth %d, %d of %d fit, and the "
  "others need the pass over the trace. The total hit rate falls from %.4f to %.4f and OsM reads "
  "grow from %d to %d."
  % (a.cs_s, z.cs_s, a.depth, a.fits, a.depth, z.depth, z.fits, z.depth, a.hit_rate, z.hit_rate,
     a.osm_reads, z.osm_reads))
w("")
w("## Every run's wall time (s)\n")
w("| depth | voxelize | tracegen | cachesim |")
w("|---:|---|---|---|")
for i in range(len(t)):
    r = t.iloc[i]
    w("| %d | %s | %s | %s |" % (r.depth, r.vox_all, r.tg_all, r.cs_all))
w("")
open(dst, "w").write("\n".join(out))
EOF
mv -f -- "$out.tmp" "$out" || die "$out: cannot rename $out.tmp"
cat -- "$out"
