#!/usr/bin/env bash
# test_sweep_cli.sh BINDIR: the sweep runner end to end.
#
#   1. plan: the counts of a small design;
#   2. run: a reference results file from one uninterrupted run, and a
#      second run that finds everything done;
#   3. kill -9: runs killed at random moments, then resumed, until one
#      completes; the result must hold exactly the reference's rows (no
#      point lost, none twice, no half row);
#   4. repair: a cut last line and a point with missing rows are dropped
#      and redone;
#   5. GNU parallel for real: export, run the driver with 2 jobs, and the
#      merged file must hold the reference's rows; the Slurm export is
#      checked for its array range;
#   6. merge: idempotent (a file merged with itself is itself), and rows
#      that disagree are an error;
#   7. bad input: an unknown key, an empty factor list, a missing file whose
#      name holds a newline, an unknown command, a missing or a second
#      FILE, an unknown option, each one line on stderr and exit status != 0;
#   0. (first) sweep --help describes every option of its synopsis
#      (help_gaps.sh).
set -euo pipefail
bin=${1:?usage: test_sweep_cli.sh BINDIR}
sweep=$bin/sweep
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
rows() { tail -n +2 "$1" | sort; }

# --help describes every option of the synopsis (help_gaps.sh).
gaps=$(bash "$(dirname -- "${BASH_SOURCE[0]}")/help_gaps.sh" "$sweep") || fail "sweep --help: $gaps"

cat > "$t/s.yaml" <<'EOF'
name: clitest
trace:
  scene: [bunny]
  depth: [5, 6]
  res: [160x120]
  tile: [2, 10]
  units: [1, 2]
cache:
  preset: [thesis, naive]
  lines: [64, 512]
  ways: [2, full]
constraints: ["lines >= ways"]
EOF
export OCTRACE_CACHE=$t/cache

# 1. plan: 2 scenes, 8 traces, per trace 2 lines x 2 ways thesis + 1 naive.
"$sweep" plan "$t/s.yaml" > "$t/plan.txt"
grep -q "2 scenes" "$t/plan.txt" || fail "plan: scenes: $(cat "$t/plan.txt")"
grep -q "8 traces" "$t/plan.txt" || fail "plan: traces"
grep -q "40 points" "$t/plan.txt" || fail "plan: points: $(cat "$t/plan.txt")"

# 2. the reference run, and a rerun that has nothing to do.
"$sweep" run "$t/s.yaml" -j 2 -o "$t/ref.csv" --quiet
n=$(tail -n +2 "$t/ref.csv" | wc -l)
[ "$n" -gt 40 ] || fail "run: only $n rows"
points=$(tail -n +2 "$t/ref.csv" | cut -d, -f16 | sort -u | wc -l)
[ "$points" -eq 40 ] || fail "run: $points points, want 40"
cp "$t/ref.csv" "$t/again.csv"
"$sweep" run "$t/s.yaml" -j 2 -o "$t/again.csv" 2> "$t/again.err"
cmp -s "$t/ref.csv" "$t/again.csv" || fail "rerun changed a complete results file"
grep -q "0 points written" "$t/again.err" || fail "rerun: $(cat "$t/again.err")"

# 3. kill -9 at random moments, resume, until a run completes.  A fresh
# cache each time would only test the tools; the cache is kept (traces are
# reused) but the results file starts empty.
rm -f "$t/k.csv"
for _ in $(seq 1 30); do
  "$sweep" run "$t/s.yaml" -j 2 -o "$t/k.csv" --quiet 2>/dev/null &
  pid=$!
  sleep "0.0$((RANDOM % 10))"
  kill -9 "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
done
"$sweep" run "$t/s.yaml" -j 2 -o "$t/k.csv" --quiet
diff <(rows "$t/ref.csv") <(rows "$t/k.csv") > /dev/null || fail "kill -9: rows differ from the reference"

# 4. repair: cut the last line in half, and drop one row of another point.
cp "$t/ref.csv" "$t/cut.csv"
head -c -20 "$t/ref.csv" > "$t/cut.csv"
sed -i '3d' "$t/cut.csv"
"$sweep" run "$t/s.yaml" -j 2 -o "$t/cut.csv" 2> "$t/cut.err"
grep -q "dropped" "$t/cut.err" || fail "repair: no message: $(cat "$t/cut.err")"
diff <(rows "$t/ref.csv") <(rows "$t/cut.csv") > /dev/null || fail "repair: rows differ"

# 5. GNU parallel, for real, with 2 jobs; and the Slurm script.
"$sweep" export "$t/s.yaml" --gnu-parallel -o "$t/gp" --quiet
[ "$(wc -l < "$t/gp/traces.txt")" -eq 8 ] || fail "export: trace jobs"
bash "$t/gp/run-parallel.sh" -j 2 > /dev/null 2> "$t/gp.err" || fail "parallel: $(tail -3 "$t/gp.err")"
diff <(rows "$t/ref.csv") <(rows "$t/gp/results.csv") > /dev/null || fail "parallel: rows differ"
"$sweep" export "$t/s.yaml" --slurm -o "$t/sl" --quiet
grep -q -- "--array=0-7" "$t/sl/sweep.sbatch" || fail "slurm: array range"

# 6. merge: idempotent; a disagreeing row is an error.
"$sweep" merge "$t/ref.csv" "$t/ref.csv" "$t/gp/results.csv" -o "$t/m.csv" --quiet
cmp -s <(rows "$t/ref.csv") <(rows "$t/m.csv") || fail "merge: not idempotent"
sed '2s/,simulated,/,fits,/; 2s/,curve,/,fits,/; 2s/,bypass,/,fits,/' "$t/ref.csv" > "$t/bad.csv"
if cmp -s "$t/bad.csv" "$t/ref.csv"; then sed -i '2s/,fits,/,curve,/' "$t/bad.csv"; fi
if "$sweep" merge "$t/ref.csv" "$t/bad.csv" -o "$t/m2.csv" 2> "$t/m2.err"; then fail "merge: conflict accepted"; fi
[ "$(wc -l < "$t/m2.err")" -eq 1 ] || fail "merge: error not one line"
[ ! -e "$t/m2.csv" ] || fail "merge: output left after an error"

# 7. bad input.
sed 's/tile:/tiles:/' "$t/s.yaml" > "$t/bad1.yaml"
sed 's/units: \[1, 2\]/units: []/' "$t/s.yaml" > "$t/bad2.yaml"
for f in bad1 bad2; do
  if "$sweep" plan "$t/$f.yaml" > /dev/null 2> "$t/$f.err"; then fail "$f accepted"; fi
  [ "$(wc -l < "$t/$f.err")" -eq 1 ] || fail "$f: not one line: $(cat "$t/$f.err")"
  grep -q "$f.yaml" "$t/$f.err" || fail "$f: message does not name the file"
done
if "$sweep" plan "$t/"$'new\nline.yaml' > /dev/null 2> "$t/nl.err"; then fail "missing file accepted"; fi
[ "$(wc -l < "$t/nl.err")" -eq 1 ] || fail "a newline in a file name: not one line: $(cat "$t/nl.err")"
for args in "frobnicate $t/s.yaml" "plan" "run $t/s.yaml $t/s.yaml"; do
  # shellcheck disable=SC2086  # the words are the arguments
  if "$sweep" $args > /dev/null 2> "$t/cmd.err"; then fail "sweep $args accepted"; fi
  [ "$(wc -l < "$t/cmd.err")" -eq 1 ] || fail "sweep $args: not one line: $(cat "$t/cmd.err")"
done
if "$sweep" run "$t/s.yaml" --frobnicate 2> "$t/opt.err"; then fail "unknown option accepted"; fi
[ "$(wc -l < "$t/opt.err")" -eq 1 ] || fail "unknown option: not one line"
echo "sweep_cli: all passed"
