#!/usr/bin/env bash
# help_gaps.sh TOOL: whether TOOL --help documents every option it takes.
#
# TOOL --help must exit 0, print to stdout and nothing to stderr.  Its text
# is a synopsis (the usage: lines and their continuations), then one
# description entry per option, each starting with two spaces and the
# option (or a comma list of options: "  --eye, --target, --up x,y,z").
# Every option the synopsis names (a word starting with -) must start an
# entry.  Prints each one that does not, and exits 1 then or when --help
# fails; exit 0 and no output when the help is whole.  Used by the CLI tests
# of tracegen, voxelize, cachesim and sweep.
set -uo pipefail
tool=${1:?usage: help_gaps.sh TOOL}
out=$("$tool" --help 2> /dev/null) || { echo "$tool --help: exit status $?"; exit 1; }
err=$("$tool" --help 2>&1 > /dev/null)
[ -z "$err" ] || { echo "$tool --help wrote to stderr: $err"; exit 1; }
[ -n "$out" ] || { echo "$tool --help printed nothing"; exit 1; }
# The synopsis ends at the first entry.
synopsis=$(printf '%s\n' "$out" | awk '/^  [^ ]/ { exit } { print }')
entries=$(printf '%s\n' "$out" | awk 'f || /^  [^ ]/ { f = 1; print }')
[ -n "$entries" ] || { echo "$tool --help: no option descriptions"; exit 1; }
gaps=0
for opt in $(printf '%s\n' "$synopsis" | grep -oE '(^|[[ |(])-{1,2}[a-z0-9][-a-z0-9]*' |
             sed -E 's/^[[ |(]//' | sort -u); do
  # An entry: two spaces, maybe "-x, --y, " before it, the option, then a
  # space, a comma or the end of the line.
  if ! printf '%s\n' "$entries" | grep -qE -- "^  (-[^ ,]*, )*${opt}([ ,]|\$)"; then
    echo "$tool --help: $opt is in the synopsis but has no entry"
    gaps=1
  fi
done
exit "$gaps"
