# shellcheck shell=bash disable=SC2034,SC2154  # it shares variables with the scripts that source it
# bench_lib.sh: what the benchmark scripts of tests/bench share (sourced by
# bench_tracegen.sh, bench_sampling.sh and bench_depth.sh after they set
# $prog).
#
#   die MSG        one line "PROG: MSG" on stderr, exit 1; called in a
#                  command substitution it also ends the script (TERM,
#                  whose trap exits 1 and cleans up)
#   now_us         microseconds since the epoch (bash's EPOCHREALTIME)
#   us_s US        seconds with 3 decimals from microseconds
#   bench_facts ARGS...   after the runs: sets load_end, machine_cpu,
#                  mem_gib, rev (the checkout's revision, or empty) and
#                  cmdline (how the script was run, ARGS being its "$@"),
#                  for the report's provenance lines
#   need_bins BUILD TOOL...   dies unless each BUILD/bin/TOOL is executable
#   bench_tmp      makes the temp dir $tmp (named after $prog) and the traps
#                  that remove it and $out.tmp on exit
#   bench_run LABEL OUT ERR CMD...   runs CMD, stdout to OUT and stderr to
#                  ERR, its wall time in microseconds to $wall_us; dies with
#                  ERR's first line if CMD fails.  With BENCH_RSS set (to
#                  /usr/bin/time), CMD runs under it and its peak resident
#                  memory in KiB goes to $rss_kb.

die() {
  printf '%s: %s\n' "$prog" "$*" >&2
  [ "$BASHPID" = "$$" ] || kill -TERM "$$"
  exit 1
}

now_us() { local t=$EPOCHREALTIME; echo $((10#${t%.*} * 1000000 + 10#${t#*.})); }

us_s() { printf '%d.%03d' $(($1 / 1000000)) $((($1 % 1000000 + 500) / 1000)); }

bench_facts() {
  load_end=$(cut -d' ' -f1-3 /proc/loadavg)
  machine_cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -n 1)
  mem_gib=$(awk '/^MemTotal:/ {printf "%.0f", $2 / 1048576}' /proc/meminfo)
  local src
  src=$(cd -- "$(dirname -- "${BASH_SOURCE[0]}")/../.." && pwd)
  rev=""
  if git -C "$src" rev-parse --short HEAD >/dev/null 2>&1; then
    rev=$(git -C "$src" rev-parse --short HEAD)
    git -C "$src" diff-index --quiet HEAD -- 2>/dev/null || rev+=" plus uncommitted changes"
  fi
  cmdline=$(printf '%q ' bash "$0" "$@"); cmdline=${cmdline% }
}

need_bins() {
  local build=$1 t; shift
  for t in "$@"; do
    [ -x "$build/bin/$t" ] || die "$build/bin/$t: not found or not executable"
  done
}

bench_tmp() {
  tmp=$(mktemp -d "${TMPDIR:-/tmp}/${prog}_XXXXXX") || die "cannot create a temp dir"
  trap 'rm -rf -- "$tmp"; rm -f -- "$out.tmp"' EXIT
  trap 'exit 1' INT TERM HUP
}

bench_run() {
  local label=$1 o=$2 e=$3; shift 3
  local t0 t1 rc=0
  [ -n "${BENCH_RSS:-}" ] && set -- "$BENCH_RSS" -f '%M' -o "$tmp/rss" "$@"
  t0=$(now_us)
  "$@" >"$o" 2>"$e" || rc=$?
  t1=$(now_us)
  wall_us=$((t1 - t0))
  if [ $rc -ne 0 ]; then
    local why
    why=$(grep -m1 . "$e" 2>/dev/null || true)
    die "$label failed (exit $rc)${why:+: $why}"
  fi
  if [ -n "${BENCH_RSS:-}" ]; then
    rss_kb=$(tail -n 1 "$tmp/rss")
    [[ $rss_kb =~ ^[0-9]+$ ]] || die "$label: $BENCH_RSS gave no peak memory"
  fi
}
