# shellcheck shell=bash
# check_lib.sh: the harness the shell tests share (sourced by
# test_cachesim_cli.sh, test_tracegen_cli.sh and test_analyze.sh).
#
#   $tmp             a temp dir, removed when the script exits
#   check NAME EXPR  a pass when EXPR (eval'd) holds, else "FAIL: NAME"
#   ok, ko NAME      count a pass, or a failure, by hand
#   check_help TOOL...  a check per TOOL (a path) that its --help describes
#                    every option of its synopsis (help_gaps.sh)
#   check_done       prints the counts; the script ends with it, so its
#                    exit status says whether nothing failed

tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
pass=0 fail=0
ok() { pass=$((pass + 1)); }
ko() { fail=$((fail + 1)); echo "FAIL: $*"; }
check() { if eval "$2"; then ok; else ko "$1"; fi; }
check_help() {
  local t gaps
  for t in "$@"; do
    gaps=$(bash "$(dirname -- "${BASH_SOURCE[0]}")/help_gaps.sh" "$t")
    check "${t##*/} --help documents its options: $gaps" '[ -z "$gaps" ]'
  done
}
check_done() { echo "$pass passed, $fail failed"; [ "$fail" -eq 0 ]; }
