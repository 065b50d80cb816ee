#!/usr/bin/env bash
# shellcheck disable=SC2034  # variables that check's eval'd expressions read
# test_cachesim_cli.sh BINDIR: cachesim end to end on a real scene's trace,
# and its handling of bad input.
#   - the bunny voxelized at depth 6, traced at 160x120 on 2 units;
#   - presets naive and thesis:4096 to CSV: the header has exactly the
#     documented columns, every row has as many fields, and the naive
#     config's all-units total reads the OsM once per read: osm_reads ==
#     naive_reads == the accesses traceinfo reports;
#   - a shared L2 (thesis:64 plus --level l2:...): an l2 row per unit and
#     for all units, whose OsM reads are the all-units total's and no more
#     than without the L2;
#   - the same to JSON parses (Debian's python3) and agrees with the CSV;
#   - --explain writes one line per (config, depth) to stderr, none to the
#     output;
#   - -o replaces its file only on success: a failing run leaves an old
#     file as it was, and no temporary file is left in the directory;
#   - every bad command line exits 2, every bad file exits 1, each with one
#     line on stderr (also when a file name, or a config key through a JSON
#     escape, holds a newline), and none leaves an output file;
#   - cachesim --help and traceinfo --help describe every option of their
#     synopsis (help_gaps.sh).
set -u
bin=$1
# shellcheck source-path=SCRIPTDIR source=check_lib.sh
. "$(dirname -- "${BASH_SOURCE[0]}")/check_lib.sh"
py=/usr/bin/python3

check_help "$bin/cachesim" "$bin/traceinfo"

"$bin/voxelize" bunny -d 6 -o "$tmp/b.vdb" --quiet >/dev/null 2>"$tmp/err" || { echo "voxelize failed: $(cat "$tmp/err")"; exit 1; }
"$bin/tracegen" "$tmp/b.vdb" --res 160x120 --units 2 --threads 2 --quiet -o "$tmp/t.trace" >/dev/null 2>"$tmp/err" \
  || { echo "tracegen failed: $(cat "$tmp/err")"; exit 1; }
accesses=$("$bin/traceinfo" "$tmp/t.trace" | sed -n 's/^accesses: //p')
check "traceinfo gives the accesses" '[ -n "$accesses" ] && [ "$accesses" -gt 0 ]'

# CSV of both presets.
"$bin/cachesim" "$tmp/t.trace" --preset naive --preset thesis:4096 --format csv -o "$tmp/out.csv" \
  >"$tmp/stdout" 2>"$tmp/err"
check "csv run exits 0" '[ $? -eq 0 ]'
check "csv run is quiet" '[ ! -s "$tmp/err" ] && [ ! -s "$tmp/stdout" ]'
header='trace,config,unit,level,accesses,hits,misses,compulsory,capacity,conflict,hit_rate,osm_reads,naive_reads,cache_bytes,osm_bytes,how,hit_rate_err'
check "csv header" '[ "$(head -n 1 "$tmp/out.csv")" = "$header" ]'
ncol=$(echo "$header" | tr , '\n' | wc -l)
check "every csv row has $ncol fields" '[ -z "$(awk -F, -v n=$ncol "NF != n" "$tmp/out.csv")" ]'
# Rows: 2 configs x (2 units + all) x (6 depths + total).
check "csv row count" '[ "$(tail -n +2 "$tmp/out.csv" | wc -l)" -eq 42 ]'
naive_total=$(awk -F, '$2 == "naive" && $3 == "all" && $4 == "total"' "$tmp/out.csv")
check "naive total row" '[ -n "$naive_total" ]'
check "naive osm_reads == accesses" '[ "$(echo "$naive_total" | cut -d, -f12)" = "$accesses" ]'
check "naive naive_reads == accesses" '[ "$(echo "$naive_total" | cut -d, -f13)" = "$accesses" ]'
check "naive accesses == accesses" '[ "$(echo "$naive_total" | cut -d, -f5)" = "$accesses" ]'
check "naive hits 0" '[ "$(echo "$naive_total" | cut -d, -f6)" = 0 ]'
thesis_total=$(awk -F, '$2 == "thesis:4096" && $3 == "all" && $4 == "total"' "$tmp/out.csv")
check "thesis total reads fewer" '[ -n "$thesis_total" ] && [ "$(echo "$thesis_total" | cut -d, -f12)" -lt "$accesses" ]'
check "thesis 3C sums to misses" '[ -z "$(awk -F, "NR > 1 && \$8 != \"\" && \$8 + \$9 + \$10 != \$7" "$tmp/out.csv")" ]'

# A shared L2 behind the thesis's caches: an l2 row for each unit and for
# all units (2 x (6 depths + l2 + total) + the same for all); the all-units
# l2 row's OsM reads are the all-units total's, and no more than the same
# config's without the L2 (the L2 only sees what the private caches miss).
"$bin/cachesim" "$tmp/t.trace" --preset thesis:64 --level l2:lines=1024,ways=4 --format csv \
  -o "$tmp/l2.csv" 2>"$tmp/err"
check "l2 run exits 0" '[ $? -eq 0 ] && [ ! -s "$tmp/err" ]'
check "l2 csv row count" '[ "$(tail -n +2 "$tmp/l2.csv" | wc -l)" -eq 24 ]'
check "l2 rows: units 0, 1, all" '[ "$(awk -F, "NR > 1 && \$4 == \"l2\" {printf \"%s \", \$3}" "$tmp/l2.csv")" = "0 1 all " ]'
l2_all=$(awk -F, '$3 == "all" && $4 == "l2" {print $12}' "$tmp/l2.csv")
l2_total=$(awk -F, '$3 == "all" && $4 == "total" {print $12}' "$tmp/l2.csv")
check "all-units l2 osm_reads == total osm_reads" '[ -n "$l2_all" ] && [ "$l2_all" = "$l2_total" ]'
check "l2 requests are summed over units" '[ "$(awk -F, "\$4 == \"l2\" && \$3 != \"all\" {s += \$5} END {print s}" "$tmp/l2.csv")" = "$(awk -F, "\$4 == \"l2\" && \$3 == \"all\" {print \$5}" "$tmp/l2.csv")" ]'
check "l2 3C sums to its misses" '[ -z "$(awk -F, "\$4 == \"l2\" && \$8 != \"\" && \$8 + \$9 + \$10 != \$7" "$tmp/l2.csv")" ]'
"$bin/cachesim" "$tmp/t.trace" --preset thesis:64 --format csv -o "$tmp/nol2.csv" 2>"$tmp/err"
nol2_total=$(awk -F, '$3 == "all" && $4 == "total" {print $12}' "$tmp/nol2.csv")
check "an l2 reads the OsM no more" '[ -n "$nol2_total" ] && [ "$l2_total" -le "$nol2_total" ] && [ "$l2_total" -gt 0 ]'

# JSON of the same: parses, and the thesis's outputs match the CSV.
"$bin/cachesim" "$tmp/t.trace" --preset naive --preset thesis:4096 --format json -o "$tmp/out.json" 2>"$tmp/err"
check "json run exits 0" '[ $? -eq 0 ]'
check "json parses and agrees" '$py -c "
import csv, json, sys
d = json.load(open(sys.argv[1]))
rows = list(csv.DictReader(open(sys.argv[2])))
tot = {r[\"config\"]: r for r in rows if r[\"unit\"] == \"all\" and r[\"level\"] == \"total\"}
cf = {c[\"name\"]: c for c in d[0][\"configs\"]}
assert set(cf) == {\"naive\", \"thesis:4096\"}, cf
for name, c in cf.items():
    assert c[\"external.mem.read.count\"] == int(tot[name][\"osm_reads\"]), name
    assert c[\"mem.total.reads\"] == int(tot[name][\"naive_reads\"]) == $accesses, name
assert len(d[0][\"rows\"]) == len(rows)
" "$tmp/out.json" "$tmp/out.csv"'

# --explain: one line per (config, depth) on stderr, nothing of it in the output.
"$bin/cachesim" "$tmp/t.trace" --preset naive --preset thesis:4096 --format csv --explain \
  >"$tmp/stdout" 2>"$tmp/err"
check "explain run exits 0" '[ $? -eq 0 ]'
check "explain lines on stderr" '[ "$(grep -c "^explain: " "$tmp/err")" -eq 12 ]'
check "only explain lines on stderr" '[ "$(wc -l <"$tmp/err")" -eq 12 ]'
check "no explain in the output" '! grep -q explain "$tmp/stdout"'
check "explain names the decision" 'grep -q "bypass" "$tmp/err" && grep -q "fits" "$tmp/err"'

# -o is atomic: a failing run keeps the old file, and leaves no temp file.
echo "old" >"$tmp/keep.csv"
head -c 2000 "$tmp/t.trace" >"$tmp/cut.trace"
"$bin/cachesim" "$tmp/cut.trace" --preset naive -o "$tmp/keep.csv" >/dev/null 2>"$tmp/err"
check "failing run exits 1" '[ $? -eq 1 ]'
check "failing run keeps the old output" '[ "$(cat "$tmp/keep.csv")" = old ]'
"$bin/cachesim" "$tmp/t.trace" --preset naive --format csv -o "$tmp/keep.csv" >/dev/null 2>"$tmp/err"
check "a good run replaces it" '[ "$(head -n 1 "$tmp/keep.csv")" = "$header" ]'

# Bad inputs: exit code, one line on stderr, no output file.
printf 'configs:\n  - name: x\n    default: {lines: 64, colour: red}\n' >"$tmp/badkey.yaml"
printf '{"configs": [{"name": "x", "unified": {"li\\nes": {"a": 0}}}]}\n' >"$tmp/nlkey.json"
bad() {
  local want=$1; shift
  rm -f "$tmp/o.csv"
  "$bin/cachesim" "$@" -o "$tmp/o.csv" >/dev/null 2>"$tmp/err"; local rc=$?
  check "exit $want for: $*" "[ $rc -eq $want ]"
  check "one line for: $*" '[ "$(wc -l <"$tmp/err")" -eq 1 ]'
  check "no output for: $*" '[ ! -e "$tmp/o.csv" ]'
}
bad 2 "$tmp/t.trace" --preset naive --bogus
bad 2 "$tmp/t.trace" --preset fancy
bad 2 "$tmp/t.trace" --preset thesis:0
bad 2 "$tmp/t.trace" --level 4-9:lines=0
bad 2 "$tmp/t.trace" --level 4-9:colour=red
bad 2 "$tmp/t.trace" --level deep:lines=8
bad 2 "$tmp/t.trace"
bad 2 --preset naive
bad 1 "$tmp/missing.trace" --preset naive
bad 1 "$tmp/"$'new\nline.trace' --preset naive
bad 1 "$tmp/cut.trace" --preset naive
bad 1 "$tmp/t.trace" --config "$tmp/badkey.yaml"
bad 1 "$tmp/t.trace" --config "$tmp/nlkey.json"
bad 1 "$tmp/t.trace" --config "$tmp/missing.yaml"
# A corrupt payload byte: the file opens, the decode fails.
# The byte is chosen so that traceinfo --no-verify (header, footer, index)
# still accepts the file and a full verify does not.
size=$(stat -c %s "$tmp/t.trace")
flipped=0
for frac in 3 2 4 5 6; do
  cp "$tmp/t.trace" "$tmp/flip.trace"
  printf '\x5a' | dd of="$tmp/flip.trace" bs=1 seek=$((size / frac)) conv=notrunc status=none
  if "$bin/traceinfo" --no-verify "$tmp/flip.trace" >/dev/null 2>&1 &&
     ! "$bin/traceinfo" "$tmp/flip.trace" >/dev/null 2>&1; then flipped=1; break; fi
done
check "a payload byte flipped, footer intact" '[ $flipped -eq 1 ]'
bad 1 "$tmp/flip.trace" --preset thesis:64
bad 1 "$tmp/flip.trace" --level default:lines=8,policy=opt
check "no temp files left" '[ -z "$(ls -A "$tmp" | grep -v -x -e b.vdb -e t.trace -e out.csv -e out.json -e stdout -e err -e keep.csv -e l2.csv -e nol2.csv -e cut.trace -e flip.trace -e badkey.yaml -e nlkey.json)" ]'
check_done
