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
