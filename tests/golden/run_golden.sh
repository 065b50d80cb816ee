#!/usr/bin/env bash
# run_golden.sh TRACEINFO DIR: the golden-file test of the trace reader.
#   good/NAME.trace  must pass `traceinfo` (full verification) with exit 0,
#                    and `traceinfo --dump` must print exactly good/NAME.dump;
#   bad/NAME.trace   must make `traceinfo` exit 1 with exactly one line on
#                    stderr, `traceinfo: PATH: ...`, containing bad/NAME.err.
# Prints one line per file and "N passed, M failed".
set -u
ti=$1 dir=$2
pass=0 fail=0
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
ok() { pass=$((pass + 1)); echo "ok   $1"; }
ko() { fail=$((fail + 1)); echo "FAIL $1: $2"; }
for f in "$dir"/good/*.trace; do
  n=$(basename "$f" .trace)
  if ! "$ti" "$f" >"$tmp/info" 2>"$tmp/err"; then ko "good/$n" "traceinfo failed: $(cat "$tmp/err")"; continue; fi
  grep -q '^verified: yes$' "$tmp/info" || { ko "good/$n" "not verified"; continue; }
  "$ti" --dump "$f" >"$tmp/dump" 2>"$tmp/err" || { ko "good/$n" "dump failed: $(cat "$tmp/err")"; continue; }
  cmp -s "$tmp/dump" "$dir/good/$n.dump" || { ko "good/$n" "dump differs from $n.dump"; continue; }
  ok "good/$n"
done
for f in "$dir"/bad/*.trace; do
  n=$(basename "$f" .trace)
  want=$(cat "$dir/bad/$n.err")
  "$ti" "$f" >"$tmp/out" 2>"$tmp/err"; rc=$?
  lines=$(wc -l <"$tmp/err")
  if [ $rc -ne 1 ]; then ko "bad/$n" "exit $rc, want 1"; continue; fi
  if [ "$lines" -ne 1 ]; then ko "bad/$n" "$lines lines on stderr, want 1"; continue; fi
  if [ -s "$tmp/out" ]; then ko "bad/$n" "printed output on stdout"; continue; fi
  case "$(cat "$tmp/err")" in
    "traceinfo: $f: "*"$want"*) ok "bad/$n" ;;
    *) ko "bad/$n" "got: $(cat "$tmp/err") want: $want" ;;
  esac
done
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
