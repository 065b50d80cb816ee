#!/usr/bin/env bash
# bench_tracegen.sh BUILD_DIR OUT.md: tracegen's speed, and OpenVDB's
# vdb_render as the baseline in the same run (issue 3 section 5).
#
# A benchmark, not a test: it times, compares and reports; it fails only
# when a step fails or when the two renderers demonstrably did not cast the
# same rays.  The figures are for the bunny at depth 10, 1920x1080 pinhole
# rays from tracegen's default framing, 2x2 tiles, one unit, the ordered
# traversal in double precision.
#
# Steps (numbered as in the code):
#   1. voxelize the bunny at depth 10 (wall time, voxelize's default threads);
#   2. tracegen with 1 thread without a trace, then with -o, best of 3 each,
#      then the same with 2 threads; tracegen's own render_s/mrays_per_s are
#      the figures, the process wall time is kept beside them; every run
#      must report the same rays/hits/reads and the 2-thread trace must be
#      byte-identical to the 1-thread one.  The SVO build time and bytes per
#      internal node are tracegen's lines too (every run builds the SVO; the
#      range of the build time over all runs is kept);
#   3. the trace header: the camera for step 4, the rays meeting the root;
#   4. the baseline: bunny00.off -> OBJ -> vdb_tool -mesh2ls d=1024 (the
#      same resolution as depth 10), rendered by vdb_render with one CPU from
#      the trace header's eye, target and up, and the horizontal fov that
#      matches tracegen's vertical one; its "ray-tracing ... completed in X
#      sec", best of 3.  The image is written as PPM so that the lit pixels
#      can be counted without a PNG decoder: their fraction must be within
#      CHECK_HITS_REL of tracegen's hit fraction, or the cameras differ;
#   5. the report: OUT.md.tmp, renamed to OUT.md, and the same on stdout.
# Any failing step prints one line "bench_tracegen: ..." on stderr and
# exits 1 (2 for a bad command line); the temp dir and OUT.md.tmp go on
# exit either way.
#
# Knobs (environment):
#   RUNS            runs per timed setting, default 3; the best is reported.
#   CHECK_HITS_REL  allowed relative gap between vdb_render's lit-pixel
#                   fraction and tracegen's hit fraction, default 0.03.  The
#                   level set is the mesh's surface and the voxels stand
#                   about half a voxel proud of it, and diffuse-shaded
#                   grazing pixels can round to black, so the two differ by
#                   under 1% on the bunny; a wrong camera moves it by far
#                   more.
#   TMPDIR          where the temp dir goes (about 80 MB).
set -uo pipefail
export LC_ALL=C
prog=bench_tracegen
py=/usr/bin/python3
runs=${RUNS:-3}
check_rel=${CHECK_HITS_REL:-0.03}
res_w=1920 res_h=1080

# shellcheck source-path=SCRIPTDIR source=bench_lib.sh
. "$(dirname -- "${BASH_SOURCE[0]}")/bench_lib.sh"
[ $# -eq 2 ] || { printf 'usage: %s BUILD_DIR OUT.md\n' "$0" >&2; exit 2; }
build=$1 out=$2
[[ $runs =~ ^[1-9][0-9]*$ ]] || { printf '%s: RUNS=%s: not a positive integer\n' "$prog" "$runs" >&2; exit 2; }
[[ $check_rel =~ ^[0-9]+(\.[0-9]+)?$ ]] || { printf '%s: CHECK_HITS_REL=%s: not a number\n' "$prog" "$check_rel" >&2; exit 2; }
need_bins "$build" voxelize tracegen traceinfo
[ -x "$py" ] || die "$py: not found"
vdb_tool=$(command -v vdb_tool) || die "vdb_tool: not on PATH (Debian package openvdb-tools)"
vdb_render=$(command -v vdb_render) || die "vdb_render: not on PATH (Debian package openvdb-tools)"
cgal_data=/usr/share/doc/libcgal-dev/data.tar.gz
[ -r "$cgal_data" ] || die "$cgal_data: not readable (Debian package libcgal-dev)"
outdir=$(dirname -- "$out")
[ -d "$outdir" ] || die "$out: directory $outdir does not exist"

bench_tmp

# Arithmetic on numbers this script has validated: calc EXPR FORMAT.
calc() { "$py" -c 'import math, sys; print(format(eval(sys.argv[1], {"math": math}), sys.argv[2]))' "$1" "$2" \
  || die "arithmetic failed: $1"; }

# run LABEL NAME CMD...: CMD's stdout to $tmp/NAME.out, stderr to
# $tmp/NAME.err, its wall time in microseconds to $wall_us; dies with the
# first line of stderr if it fails.
run() { local label=$1 name=$2; shift 2; bench_run "$label" "$tmp/$name.out" "$tmp/$name.err" "$@"; }

# field FILE KEY LABEL: the number after "KEY: " on a line of FILE.
field() {
  local v
  v=$(sed -n "s/^$2: *//p" "$1" | head -n 1)
  [[ $v =~ ^[0-9]+(\.[0-9]+)?$ ]] || die "$3 printed no number on a '$2:' line"
  echo "$v"
}

load_start=$(cut -d' ' -f1-3 /proc/loadavg)

# 1. The scene.
run "voxelize" vox "$build/bin/voxelize" bunny -d 10 -o "$tmp/bunny10.vdb" --quiet
vox_s=$(us_s "$wall_us")

# 2. tracegen, 1 and 2 threads, without and with a trace.  For each setting:
#    best Mrays/s, its render_s, every run's Mrays/s, the best wall time.
tg_common=(--res "${res_w}x${res_h}" --tile 2 --units 1 --quiet)
declare -A best_mr best_rs all_mr best_wall
build_min="" build_max="" bpn="" rays="" hits="" reads=""
for threads in 1 2; do
  for mode in none trace; do
    key=t$threads.$mode
    extra=()
    [ "$mode" = trace ] && extra=(-o "$tmp/b.trace")
    for ((i = 1; i <= runs; i++)); do
      label="tracegen (--threads $threads, ${mode/none/no trace}, run $i)"
      run "$label" tg "$build/bin/tracegen" "$tmp/bunny10.vdb" "${tg_common[@]}" --threads "$threads" "${extra[@]}"
      mr=$(field "$tmp/tg.out" mrays_per_s "$label")
      rs=$(field "$tmp/tg.out" render_s "$label")
      bs=$(field "$tmp/tg.out" svo_build_s "$label")
      b=$(field "$tmp/tg.out" svo_bytes_per_node "$label")
      r=$(field "$tmp/tg.out" rays "$label")
      h=$(field "$tmp/tg.out" hits "$label")
      n=$(field "$tmp/tg.out" reads "$label")
      if [ -z "$rays" ]; then
        rays=$r hits=$h reads=$n bpn=$b
        [ "$rays" -eq $((res_w * res_h)) ] || die "$label: rays: $rays, expected $((res_w * res_h))"
      elif [ "$r $h $n $b" != "$rays $hits $reads $bpn" ]; then
        die "$label: rays/hits/reads/bytes per node $r/$h/$n/$b differ from the first run's $rays/$hits/$reads/$bpn"
      fi
      all_mr[$key]+="${all_mr[$key]:+, }$mr"
      if [ -z "${best_mr[$key]:-}" ] || [ "$(calc "$mr > ${best_mr[$key]}" d)" = 1 ]; then
        best_mr[$key]=$mr best_rs[$key]=$rs
      fi
      if [ -z "${best_wall[$key]:-}" ] || [ "$wall_us" -lt "${best_wall[$key]}" ]; then
        best_wall[$key]=$wall_us
      fi
      if [ -z "$build_min" ] || [ "$(calc "$bs < $build_min" d)" = 1 ]; then build_min=$bs; fi
      if [ -z "$build_max" ] || [ "$(calc "$bs > $build_max" d)" = 1 ]; then build_max=$bs; fi
    done
    if [ "$mode" = trace ]; then
      if [ "$threads" = 1 ]; then
        mv -- "$tmp/b.trace" "$tmp/b1.trace" || die "cannot keep the 1-thread trace"
      else
        cmp -s "$tmp/b1.trace" "$tmp/b.trace" || die "the 2-thread trace differs from the 1-thread trace"
      fi
    fi
  done
done

# 3. The trace header: camera, file size, rays that meet the root cube.
run "traceinfo" ti "$build/bin/traceinfo" --no-verify "$tmp/b.trace"
hdr() { local v; v=$(sed -n "s/^$1: //p" "$tmp/ti.out" | head -n 1); [ -n "$v" ] || die "traceinfo printed no '$1:' line"; echo "$v"; }
num3='^-?[0-9.e+-]+,-?[0-9.e+-]+,-?[0-9.e+-]+$'
eye=$(hdr eye) target=$(hdr target) up=$(hdr up) vfov=$(hdr fov)
for v in "$eye" "$target" "$up"; do [[ $v =~ $num3 ]] || die "traceinfo: bad vector '$v'"; done
[[ $vfov =~ ^[0-9]+(\.[0-9]+)?$ ]] || die "traceinfo: bad fov '$vfov'"
[ "$(hdr projection)" = perspective ] || die "the trace's projection is not perspective"
[ "$(hdr traversal)" = ordered ] && [ "$(hdr precision)" = double ] || die "the trace is not ordered/double"
trace_bytes=$(field "$tmp/ti.out" bytes traceinfo)
root_rays=$(field "$tmp/ti.out" level.0.accesses traceinfo)
creator=$(hdr creator)
hfov=$(calc "math.degrees(2 * math.atan(math.tan(math.radians($vfov) / 2) * $res_w / $res_h))" .10g)

# 4. The baseline.  4a: OFF -> OBJ.  The OFF is "OFF", "nv nf ne", the
#    vertices, then faces "3 a b c" (0-based); blank and comment lines are
#    skipped.  OBJ indices are 1-based.
tar -xzf "$cgal_data" -O data/meshes/bunny00.off >"$tmp/bunny.off" 2>"$tmp/tar.err" \
  || die "$cgal_data: cannot extract data/meshes/bunny00.off: $(grep -m1 . "$tmp/tar.err")"
"$py" - "$tmp/bunny.off" "$tmp/bunny.obj" 2>"$tmp/obj.err" <<'EOF' || die "OFF to OBJ: $(grep . "$tmp/obj.err" | tail -n 1)"
import sys
src, dst = sys.argv[1], sys.argv[2]
def fail(msg):
    sys.exit("%s: %s" % (src, msg))
rows = []
with open(src) as f:
    for line in f:
        t = line.split('#', 1)[0].split()
        if t:
            rows.append(t)
if not rows or rows[0] != ['OFF']:
    fail("not an OFF file")
try:
    nv, nf = int(rows[1][0]), int(rows[1][1])
except (IndexError, ValueError):
    fail("bad counts line")
if len(rows) != 2 + nv + nf:
    fail("%d vertex and face lines, the counts say %d" % (len(rows) - 2, nv + nf))
with open(dst, 'w') as o:
    for t in rows[2:2 + nv]:
        if len(t) < 3:
            fail("short vertex line")
        try:
            [float(x) for x in t[:3]]
        except ValueError:
            fail("bad vertex line: %s" % ' '.join(t))
        o.write("v %s %s %s\n" % tuple(t[:3]))
    for t in rows[2 + nv:]:
        if len(t) < 4 or t[0] != '3':
            fail("face not a triangle: %s" % ' '.join(t))
        try:
            idx = [int(x) for x in t[1:4]]
        except ValueError:
            fail("bad face line: %s" % ' '.join(t))
        if min(idx) < 0 or max(idx) >= nv:
            fail("face index out of range")
        o.write("f %d %d %d\n" % tuple(i + 1 for i in idx))
EOF

# 4b. The level set (OpenVDB's meshToLevelSet), 1024 voxels on the longest axis.
run "vdb_tool -mesh2ls" ls "$vdb_tool" -read "$tmp/bunny.obj" -mesh2ls d=1024 -write "$tmp/bunny_ls.vdb"
ls_s=$(us_s "$wall_us")
[ -s "$tmp/bunny_ls.vdb" ] || die "vdb_tool wrote no level set"

# 4c. vdb_render, one CPU, best of RUNS.  It runs in the temp dir with
#     relative names: given a path with a dot in a directory name, vdb_render
#     10.0 drops the image's extension (it writes DIR/vr for DIR/vr.ppm).
vr_in_tmp() ( cd -- "$tmp" && exec "$vdb_render" bunny_ls.vdb vr.ppm "$@" )
vr_best="" vr_all=""
for ((i = 1; i <= runs; i++)); do
  label="vdb_render (run $i)"
  rm -f -- "$tmp/vr.ppm"
  run "$label" vr vr_in_tmp -res "${res_w}x${res_h}" -cpus 1 \
    -translate "$eye" -lookat "$target" -up "$up" -fov "$hfov" -v
  cat "$tmp/vr.err" >>"$tmp/vr.out"
  x=$(grep -A1 'ray-tracing' "$tmp/vr.out" | sed -n 's/.*completed in \([0-9.e+-]*\) sec.*/\1/p' | head -n 1)
  [[ $x =~ ^[0-9]+(\.[0-9]+)?(e[+-]?[0-9]+)?$ ]] || die "$label printed no 'ray-tracing ... completed in X sec'"
  vr_all+="${vr_all:+, }$x"
  if [ -z "$vr_best" ] || [ "$(calc "$x < $vr_best" d)" = 1 ]; then vr_best=$x; fi
done
vr_lit=$("$py" - "$tmp/vr.ppm" "$res_w" "$res_h" 2>"$tmp/ppm.err" <<'EOF'
import sys
path, w, h = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
d = open(path, 'rb').read()
head = d.split(None, 4)
if len(head) < 5 or len(d) < 3 * w * h + 11 or head[0] != b'P6' or int(head[1]) != w or int(head[2]) != h or head[3] != b'255':
    sys.exit("%s: not a %dx%d 8-bit PPM" % (path, w, h))
px = d[len(d) - 3 * w * h:]
print(sum(1 for i in range(0, len(px), 3) if px[i] | px[i + 1] | px[i + 2]))
EOF
) || die "counting lit pixels: $(grep . "$tmp/ppm.err" | tail -n 1)"
vdb_version=$("$vdb_render" -version 2>&1 | sed -n 's/^OpenVDB library version: //p' | head -n 1)

# Derived figures.
hit_frac=$(calc "$hits / $rays" .6f)
lit_frac=$(calc "$vr_lit / $rays" .6f)
gap=$(calc "abs($lit_frac - $hit_frac) / $hit_frac" .4f)
[ "$(calc "$gap <= $check_rel" d)" = 1 ] \
  || die "vdb_render lit $lit_frac of the pixels, tracegen hit $hit_frac of the rays: the cameras differ"
vr_mr=$(calc "$rays / $vr_best / 1e6" .3f)
t1n=${best_mr[t1.none]} t1t=${best_mr[t1.trace]} t2n=${best_mr[t2.none]} t2t=${best_mr[t2.trace]}
ratio_n=$(calc "$t1n / $vr_mr" .2f)
ratio_t=$(calc "$t1t / $vr_mr" .2f)
scale_n=$(calc "$t2n / $t1n" .2f)
scale_t=$(calc "$t2t / $t1t" .2f)
pc2n=$(calc "$t2n / 2" .3f)
pc2t=$(calc "$t2t / 2" .3f)
met() { if [ "$(calc "$1 >= $2" d)" = 1 ]; then echo met; else echo "**not met**"; fi; }
pct() { calc "100 * $1" .1f; }

bench_facts "$@"

# 5. The report.
{
cat <<EOF
# tracegen speed against OpenVDB's vdb_render

Made on $(date -u +%Y-%m-%d) with (issue 3 section 5):

\`\`\`sh
$cmdline
\`\`\`

- Machine: $(nproc) CPUs (nproc), ${machine_cpu:-unknown CPU}; load average (1, 5, 15 min) $load_start at the start, $load_end at the end.
- Source: ${rev:-not a git checkout}; $creator; OpenVDB ${vdb_version:-unknown}.
- Scene: the bunny (bunny00.off) voxelized at depth 10, $rays rays of
  ${res_w}x${res_h}, 2x2 tiles, 1 unit, ordered traversal, double precision,
  tracegen's default framing (eye $eye, target $target, up $up,
  vertical fov $vfov deg = horizontal $hfov deg for vdb_render).
- Every timed setting is run $runs times; the best run is reported, all runs are listed.

## Figures

| figure | value | all runs |
|--------|-------|----------|
| voxelize bunny -d 10 (wall, default threads) | $vox_s s | |
| SVO build from the VDB's voxels (svo_build_s) | $build_min s | $build_min to $build_max s over $((4 * runs)) runs |
| SVO memory per internal node (svo_bytes_per_node) | $bpn B | |
| tracegen 1 thread, no trace | **$t1n Mrays/s** (render_s ${best_rs[t1.none]}) | ${all_mr[t1.none]} |
| tracegen 1 thread, with trace | **$t1t Mrays/s** (render_s ${best_rs[t1.trace]}) | ${all_mr[t1.trace]} |
| tracegen 2 threads, no trace | $t2n Mrays/s = $pc2n per core (render_s ${best_rs[t2.none]}) | ${all_mr[t2.none]} |
| tracegen 2 threads, with trace | $t2t Mrays/s = $pc2t per core (render_s ${best_rs[t2.trace]}) | ${all_mr[t2.trace]} |
| scaling 1 -> 2 threads, no trace | ${scale_n}x | |
| scaling 1 -> 2 threads, with trace | ${scale_t}x | |
| tracegen process wall, 1 thread, no trace / with trace | $(us_s "${best_wall[t1.none]}") s / $(us_s "${best_wall[t1.trace]}") s | best |
| tracegen process wall, 2 threads, no trace / with trace | $(us_s "${best_wall[t2.none]}") s / $(us_s "${best_wall[t2.trace]}") s | best |
| trace file | $trace_bytes B for $reads reads | |
| vdb_tool -mesh2ls d=1024 (wall, not a benchmark figure) | $ls_s s | |
| vdb_render -cpus 1, ray-tracing | $vr_best s = **$vr_mr Mrays/s** | $vr_all s |
| tracegen / vdb_render, 1 thread each, no trace | **${ratio_n}x** | |
| tracegen / vdb_render, 1 thread each, with trace | ${ratio_t}x | |

## Issue 3's targets

| target | measured | status |
|--------|----------|--------|
| >= 20 Mrays/s per core without trace (1 thread) | $t1n | $(met "$t1n" 20) |
| >= 8 Mrays/s per core with trace (1 thread) | $t1t | $(met "$t1t" 8) |
| >= 5x vdb_render per core (1 thread each, no trace) | ${ratio_n}x | $(met "$ratio_n" 5) |

## What the rays are

- $hits of the $rays rays hit a voxel ($(pct "$hit_frac")%); $root_rays ($(pct "$(calc "$root_rays / $rays" .6f)")%)
  meet the root cube and read at least its descriptor; the others miss the
  root cube and cost a camera ray and a box test. Reads per ray: $(calc "$reads / $rays" .3f)
  (per ray that meets the root: $(calc "$reads / $root_rays" .3f)).
- vdb_render lit $vr_lit pixels ($(pct "$lit_frac")%), within $(pct "$gap")% (relative) of
  tracegen's hits: the two renderers cast the same rays at the same bunny
  (the script fails when the gap is above $(pct "$check_rel")%).
- tracegen's render_s covers tracing and, with -o, encoding the trace; it
  excludes reading the VDB, building the SVO, the trace's final flush and
  close (the process wall times above include all of these). vdb_render's
  time covers tracing and diffuse shading of the hits; it excludes reading
  the level set and writing the image. tracegen shades nothing.
- The 2-thread trace is byte-identical to the 1-thread trace (checked).
EOF
} >"$out.tmp" || die "$out.tmp: cannot write"
mv -f -- "$out.tmp" "$out" || die "$out: cannot rename $out.tmp"
cat -- "$out"
