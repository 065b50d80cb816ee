#!/usr/bin/env bash
# shellcheck disable=SC2034  # variables that check's eval'd expressions read
# test_tracegen_cli.sh BINDIR: tracegen end to end on a real scene, and its
# handling of bad input.
#   - the bunny at depth 6: trace, EXR and PNG are written; traceinfo
#     verifies the trace and its header says what the command line asked;
#   - 1 and 2 threads give byte-identical traces (and with 3 units);
#   - every traversal (ordered, thesis, restart, shortstack:4) writes a
#     trace that verifies and whose header names it;
#   - every bad command line exits 2, every bad file exits 1, each with one
#     line on stderr naming the problem (one line even when an argument or
#     a file name holds a newline), and none leaves an output file;
#   - tracegen --help and voxelize --help describe every option of their
#     synopsis (help_gaps.sh).
set -u
bin=$1
# shellcheck source-path=SCRIPTDIR source=check_lib.sh
. "$(dirname -- "${BASH_SOURCE[0]}")/check_lib.sh"

check_help "$bin/tracegen" "$bin/voxelize"

"$bin/voxelize" bunny -d 6 -o "$tmp/b.vdb" --quiet >/dev/null 2>"$tmp/err" || { echo "voxelize failed: $(cat "$tmp/err")"; exit 1; }
"$bin/tracegen" "$tmp/b.vdb" --res 96x64 --tile 4 --units 3 --assign interleave --threads 1 --quiet \
  -o "$tmp/t1.trace" --image "$tmp/i.exr" --preview "$tmp/p.png" >"$tmp/out" 2>"$tmp/err"
check "tracegen runs" '[ $? -eq 0 ]'
check "trace written" '[ -s "$tmp/t1.trace" ]'
check "exr written" '[ -s "$tmp/i.exr" ]'
check "png written" '[ -s "$tmp/p.png" ]'
"$bin/traceinfo" "$tmp/t1.trace" >"$tmp/info" 2>&1
check "traceinfo verifies" 'grep -q "^verified: yes$" "$tmp/info"'
check "header resolution" 'grep -q "^resolution: 96x64$" "$tmp/info"'
check "header units" 'grep -q "^units: 3$" "$tmp/info"'
check "header assign" 'grep -q "^assign: interleave$" "$tmp/info"'
check "header scene" 'grep -q "^scene: bunny$" "$tmp/info"'
check "header depth" 'grep -q "^depth: 6$" "$tmp/info"'
check "all rays" 'grep -q "^rays: 6144$" "$tmp/info"'
"$bin/tracegen" "$tmp/b.vdb" --res 96x64 --tile 4 --units 3 --assign interleave --threads 2 --quiet \
  -o "$tmp/t2.trace" >/dev/null 2>&1
check "threads do not change the trace" 'cmp -s "$tmp/t1.trace" "$tmp/t2.trace"'

# Every traversal: the trace verifies and its header names the traversal.
for trav in ordered thesis restart shortstack:4; do
  rm -f "$tmp/tv.trace"
  "$bin/tracegen" "$tmp/b.vdb" --res 48x32 --tile 4 --units 2 --assign octant --traversal $trav --threads 2 \
    --quiet -o "$tmp/tv.trace" >/dev/null 2>"$tmp/err"
  check "tracegen --traversal $trav runs" '[ $? -eq 0 ]'
  "$bin/traceinfo" "$tmp/tv.trace" >"$tmp/info" 2>&1
  check "traversal $trav verifies" 'grep -q "^verified: yes$" "$tmp/info"'
  check "header says traversal $trav" 'grep -qx "traversal: $trav" "$tmp/info"'
  check "traversal $trav: all rays" 'grep -q "^rays: 3072$" "$tmp/info"' # octant: each unit has all 1536
done
rm -f "$tmp/tv.trace"

# Bad command lines: exit 2, one line, no output file.
bad_cli() {
  local want=$1; shift
  rm -f "$tmp/o.trace"
  "$bin/tracegen" "$@" -o "$tmp/o.trace" >/dev/null 2>"$tmp/err"; local rc=$?
  check "exit $want for: $*" "[ $rc -eq $want ]"
  check "one line for: $*" '[ "$(wc -l <"$tmp/err")" -eq 1 ]'
  check "no output for: $*" '[ ! -e "$tmp/o.trace" ]'
}
bad_cli 2 "$tmp/b.vdb" --res 0x10
bad_cli 2 "$tmp/b.vdb" --res 640
bad_cli 2 "$tmp/b.vdb" --tile -2
bad_cli 2 "$tmp/b.vdb" --units 70000
bad_cli 2 "$tmp/b.vdb" --assign diagonal
bad_cli 2 "$tmp/b.vdb" --traversal sideways
bad_cli 2 "$tmp/b.vdb" --traversal shortstack:0
bad_cli 2 "$tmp/b.vdb" --precision quad
bad_cli 2 "$tmp/b.vdb" --fov 200
bad_cli 2 "$tmp/b.vdb" --eye 1,2
bad_cli 2 "$tmp/b.vdb" --eye 0,0,5
bad_cli 2 "$tmp/b.vdb" --bogus
bad_cli 2 "$tmp/b.vdb" --eye 0,0,5 --target 0,0,5 --up 0,1,0
# A newline in an argument or a file name is quoted as '?': still one line.
bad_cli 2 "$tmp/b.vdb" --res $'8\nx8'
bad_cli 2 --res 8x8
"$bin/traceinfo" --dump >/dev/null 2>"$tmp/err"
check "traceinfo: no FILE exits 2" '[ $? -eq 2 ]'
check "traceinfo: no FILE, one line" '[ "$(wc -l <"$tmp/err")" -eq 1 ]'
"$bin/traceinfo" --bogus "$tmp/t1.trace" >/dev/null 2>"$tmp/err"
check "traceinfo: unknown option exits 2" '[ $? -eq 2 ]'
check "traceinfo: unknown option, one line" '[ "$(wc -l <"$tmp/err")" -eq 1 ]'
# Bad files: exit 1.
bad_cli 1 "$tmp/missing.vdb"
bad_cli 1 "$tmp/"$'new\nline.vdb'
printf 'not a vdb' >"$tmp/junk.vdb"
bad_cli 1 "$tmp/junk.vdb"
head -c 1000 "$tmp/b.vdb" >"$tmp/cut.vdb"
bad_cli 1 "$tmp/cut.vdb"
rm -f "$tmp/o.trace"
"$bin/tracegen" "$tmp/b.vdb" --res 32x32 --quiet -o "$tmp/o.trace" --image "$tmp/nodir/i.exr" >/dev/null 2>"$tmp/err"
check "bad image dir exits 1" '[ $? -eq 1 ]'
check "bad image dir leaves no trace" '[ ! -e "$tmp/o.trace" ]'
check "no temp files left" '[ -z "$(ls -A "$tmp" | grep -v -e "^b.vdb$" -e "^t[12].trace$" -e "^i.exr$" -e "^p.png$" -e "^out$" -e "^err$" -e "^info$" -e "^junk.vdb$" -e "^cut.vdb$")" ]'
check_done
