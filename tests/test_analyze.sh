#!/usr/bin/env bash
# shellcheck disable=SC2034  # variables that check's eval'd expressions read
# test_analyze.sh SRCDIR: sweeps/analyze.py on a small synthetic results file,
# and its handling of bad input.
#   - a generator (below) writes a results CSV in the sweep's long form: a
#     full factorial of 2 scenes x depths 8, 9, 10 x tiles 2, 20 x lines
#     1024, 4096 on 2 units (rows per unit and for `all`, every level plus
#     total), with thesis-like per-level hit rates and seeded noise;
#   - analyze.py exits 0 quietly and writes summary.md and every figure as
#     a non-empty PNG and SVG;
#   - summary.md has both ANOVAs, whose main-effect sums of squares agree
#     with a direct computation (the design is balanced, so type 2 sums of
#     squares are the between-level sums of squares) and whose eta^2 sum
#     to 1; both Kruskal-Wallis tables, with epsilon^2 = H / (n - 1); the
#     recommended-size table, equal to a direct computation at the default
#     tolerance and at --tolerance 100 (then the smallest size); and the
#     per-level table, whose leaf-level means agree with a direct one;
#   - a second run (another tolerance) writes byte-identical figures except
#     the one that shows the recommendation, and leaves no temporary file;
#   - a CSV missing a column, a missing file and an empty file exit 1 with
#     one line on stderr naming the file, an unknown option exits 2, and
#     none leaves a summary.md.
set -u
src=$1
py=/usr/bin/python3
an=$src/sweeps/analyze.py
# shellcheck source-path=SCRIPTDIR source=check_lib.sh
. "$(dirname -- "${BASH_SOURCE[0]}")/check_lib.sh"

# 1. The synthetic results file.
$py - "$tmp/r.csv" <<'EOF'
import random, sys
rng = random.Random(12345)
cols = ("scene,depth,res,tile,units,assign,traversal,precision,camera,preset,lines,ways,"
        "policy,line_nodes,index,point,trace_key,config,unit,level,accesses,hits,misses,"
        "compulsory,capacity,conflict,hit_rate,osm_reads,naive_reads,cache_bytes,osm_bytes,"
        "how,hit_rate_err")
out = [cols]
rays = 160 * 120
pt = 0
for si, (scene, sf) in enumerate((("bunny", 1.0), ("teapot", 0.7))):
    for depth in (8, 9, 10):
        for tile in (2, 20):
            for lines in (1024, 4096):
                pt += 1
                preset = "thesis:%d" % lines
                fac = [scene, str(depth), "160x120", str(tile), "2", "block", "ordered",
                       "float", "front", preset, str(lines), "full", "lru", "1", "low",
                       "%016x" % (pt * 7919), "%016x" % (si * 100 + depth), preset]
                per = {"0": [], "1": []}
                for lv in range(depth):
                    cap = (1, 8, 64, 512)[lv] if lv < 4 else lines   # lines of the level
                    acc = int(rays * (2 + lv) * 6 * sf)               # reads of a unit
                    distinct = min(8 ** lv, int(3 * 4 ** lv * sf))  # nodes it reads
                    for u in ("0", "1"):
                        hr = (1 - distinct / acc) * min(1.0, cap / distinct) ** 0.9
                        hr *= (0.97 if tile == 2 else 1.0) * (1 + rng.gauss(0, 0.01))
                        hr = max(0.0, min(1 - distinct / acc, hr))
                        h = int(round(acc * hr))
                        m = acc - h
                        c = min(m, distinct)
                        per[u].append([str(lv), acc, h, m, c, m - c, 0, cap * 6.0])
                rows = {u: per[u] + [["total"] + [sum(r[i] for r in per[u]) for i in range(1, 8)]]
                        for u in per}
                rows["all"] = [[a[0]] + [a[k] + b[k] for k in range(1, 8)]
                               for a, b in zip(rows["0"], rows["1"])]
                for u in ("0", "1", "all"):
                    for lv, a, h, m, c, cp, cf, cb in rows[u]:
                        out.append(",".join(fac + [u, lv, str(a), str(h), str(m), str(c),
                                                   str(cp), str(cf), "%.6f" % (h / a), str(m),
                                                   str(a), "%.1f" % cb, "%.1f" % (2.0 * m),
                                                   "simulated", "0.000000"]))
open(sys.argv[1], "w").write("\n".join(out) + "\n")
EOF
check "generator wrote the file" '[ -s "$tmp/r.csv" ]'

figs="anova_residuals_hit_rate anova_residuals_log10_osm_reads osm_reads_naive_vs_proposed
      hit_rate_by_depth tile_effect hit_rate_per_level reads_per_node hit_rate_vs_cache_size"

# 2. The analysis.
$py "$an" "$tmp/r.csv" -o "$tmp/out" >"$tmp/stdout" 2>"$tmp/err"
check "analyze exits 0" '[ $? -eq 0 ]'
check "analyze is quiet" '[ ! -s "$tmp/stdout" ] && [ ! -s "$tmp/err" ] || { cat "$tmp/err"; false; }'
check "summary.md written" '[ -s "$tmp/out/summary.md" ]'
for f in $figs; do
  for e in png svg; do
    check "$f.$e non-empty" '[ -s "$tmp/out/$f.$e" ]'
  done
  check "$f listed in summary.md" 'grep -q "^- \`$f\`: " "$tmp/out/summary.md"'
done
check "png is a PNG" '[ "$(head -c 8 "$tmp/out/tile_effect.png" | od -An -tx1 | tr -d " ")" = 89504e470d0a1a0a ]'
check "svg is an SVG" 'grep -q "<svg" "$tmp/out/tile_effect.svg"'
check "svg has no date" '! grep -q "<dc:date>" "$tmp/out/tile_effect.svg"'

# 3. summary.md against direct computations from the CSV.
$py - "$tmp/r.csv" "$tmp/out/summary.md" 0.5 <<'EOF' >"$tmp/check1" 2>&1
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
md = open(sys.argv[2]).read().splitlines()
tol = float(sys.argv[3])
bad = []

def table(title):
    """The rows (lists of cells) of the first Markdown table after TITLE."""
    i = md.index(title)
    while not md[i].startswith("|"):
        i += 1
    out = []
    while i < len(md) and md[i].startswith("|"):
        out.append([c.strip() for c in md[i].strip("|").split("|")])
        i += 1
    return out[0], out[2:]

def close(a, b, rel):
    return abs(a - b) <= rel * max(abs(a), abs(b), 1e-300)

tot = [r for r in rows if r["unit"] == "all" and r["level"] == "total"]
# ANOVA of the hit rate: between-level sums of squares of the main effects.
y = [float(r["hit_rate"]) for r in tot]
grand = sum(y) / len(y)
hdr, t = table("### ANOVA of hit rate (total)")
if hdr[:3] != ["term", "df", "sum sq"] or "eta^2" not in hdr:
    bad.append("anova header %s" % hdr)
terms = {r[0]: r for r in t}
for f, nlev in (("scene", 2), ("depth", 3), ("tile", 2), ("lines", 2)):
    if f not in terms:
        bad.append("anova has no %s row" % f); continue
    lv = {}
    for r, v in zip(tot, y):
        lv.setdefault(r[f], []).append(v)
    ss = sum(len(g) * (sum(g) / len(g) - grand) ** 2 for g in lv.values())
    if float(terms[f][1]) != nlev - 1:
        bad.append("anova %s df %s" % (f, terms[f][1]))
    if not close(float(terms[f][2]), ss, 1e-3):
        bad.append("anova %s ss %s, direct %.6g" % (f, terms[f][2], ss))
for need in ("scene:depth", "Residual"):
    if need not in terms:
        bad.append("anova has no %s row" % need)
eta = sum(float(r[hdr.index("eta^2")]) for r in t)
if abs(eta - 1) > 0.01:
    bad.append("eta^2 sum to %g" % eta)
if "### ANOVA of log10(OsM reads)" not in md:
    bad.append("no ANOVA of log10(OsM reads)")
# Kruskal-Wallis tables: one row per factor, epsilon^2 = H / (n - 1).
for title in ("### Kruskal-Wallis of hit rate (total)", "### Kruskal-Wallis of log10(OsM reads)"):
    hdr, t = table(title)
    if sorted(r[0] for r in t) != ["depth", "lines", "scene", "tile"]:
        bad.append("%s rows %s" % (title, [r[0] for r in t]))
    for r in t:
        h, n, e = float(r[hdr.index("H")]), int(r[hdr.index("n")]), float(r[hdr.index("epsilon^2")])
        if n != len(tot) or not close(e, h / (n - 1), 6e-3):  # both rounded
            bad.append("%s %s: n %d, epsilon^2 %g, H %g" % (title, r[0], n, e, h))
# Recommended sizes: per depth, mean hit rate per size, smallest within tol.
hdr, t = table("## Recommended cache size")
got = {int(r[0]): float(r[hdr.index("recommended (kB)")]) for r in t}
want = {}
for d in sorted({int(r["depth"]) for r in tot}):
    by = {}
    for r in tot:
        if int(r["depth"]) == d:
            by.setdefault(float(r["cache_bytes"]), []).append(float(r["hit_rate"]))
    mean = {s: sum(v) / len(v) for s, v in by.items()}
    best = max(mean.values())
    want[d] = min(s for s, v in mean.items() if v >= best - tol / 100 - 1e-12) / 1000
if sorted(got) != sorted(want) or any(not close(got[d], want[d], 1e-3) for d in want):
    bad.append("recommended %s, direct %s" % (got, want))
if "thesis (kB)" not in hdr:
    bad.append("no thesis column")
# Per-level table: the leaf level's mean hit rate per depth.
hdr, t = table("## Hit rate per level")
cell = {(int(r[0]), int(h[2:])): r[i] for r in t for i, h in enumerate(hdr) if i}
for d in (8, 9, 10):
    v = [float(r["hit_rate"]) for r in rows
         if r["unit"] == "all" and r["level"] == str(d - 1) and r["depth"] == str(d)]
    m = 100 * sum(v) / len(v)
    if abs(float(cell[(d - 1, d)]) - m) > 0.006:
        bad.append("per-level leaf of depth %d: %s, direct %.4f" % (d, cell[(d - 1, d)], m))
print("\n".join(bad))
sys.exit(1 if bad else 0)
EOF
check "summary.md agrees with direct computations" '[ $? -eq 0 ] || { cat "$tmp/check1"; false; }'

# 4. A second run at --tolerance 100: the smallest sizes are recommended,
#    and every figure but the recommendation's is byte-identical.
$py "$an" "$tmp/r.csv" -o "$tmp/out2" --tolerance 100 2>"$tmp/err"
check "second run exits 0" '[ $? -eq 0 ]'
$py - "$tmp/r.csv" "$tmp/out2/summary.md" <<'EOF' >"$tmp/check2" 2>&1
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["unit"] == "all" and r["level"] == "total"]
md = open(sys.argv[2]).read().splitlines()
i = md.index("## Recommended cache size")
while not md[i].startswith("|"):
    i += 1
hdr = [c.strip() for c in md[i].strip("|").split("|")]
got = {}
for line in md[i + 2:]:
    if not line.startswith("|"):
        break
    c = [x.strip() for x in line.strip("|").split("|")]
    got[int(c[0])] = float(c[hdr.index("recommended (kB)")])
want = {}
for r in rows:
    d, s = int(r["depth"]), float(r["cache_bytes"]) / 1000
    want[d] = min(want.get(d, s), s)
ok = sorted(got) == sorted(want) and all(abs(got[d] - want[d]) <= 1e-3 * want[d] for d in want)
print("" if ok else "got %s want %s" % (got, want))
sys.exit(0 if ok else 1)
EOF
check "--tolerance 100 recommends the smallest sizes" '[ $? -eq 0 ] || { cat "$tmp/check2"; false; }'
for f in $figs; do
  [ "$f" = hit_rate_vs_cache_size ] && continue
  for e in png svg; do
    check "$f.$e reproducible" 'cmp -s "$tmp/out/$f.$e" "$tmp/out2/$f.$e"'
  done
done
check "no temporary file left" '[ -z "$(ls -A "$tmp/out" "$tmp/out2" | grep "^\.")" ]'

# 5. Bad input: exit 1 (2 for a bad command line), one line, no summary.md.
cut -d, -f1-26,28- "$tmp/r.csv" >"$tmp/nohr.csv"   # drops hit_rate
: >"$tmp/empty.csv"
bad_run() {  # NAME STATUS PHRASE ARGS...: run, check status, one line, phrase
  local name=$1 want=$2 phrase=$3; shift 3
  rm -rf "$tmp/bad"
  $py "$an" "$@" >"$tmp/stdout" 2>"$tmp/err"
  local rc=$?
  check "$name: exit $want" '[ $rc -eq '"$want"' ]'
  check "$name: nothing on stdout" '[ ! -s "$tmp/stdout" ]'
  check "$name: no summary.md" '[ ! -e "$tmp/bad/summary.md" ]'
  if [ "$want" -eq 1 ]; then
    check "$name: one line on stderr" '[ "$(wc -l <"$tmp/err")" -eq 1 ] || { cat "$tmp/err"; false; }'
    check "$name: names the problem" 'grep -q -- "$phrase" "$tmp/err" || { cat "$tmp/err"; false; }'
  else
    check "$name: says what is wrong" 'grep -q -- "$phrase" "$tmp/err" || { cat "$tmp/err"; false; }'
  fi
}
bad_run "missing column" 1 "nohr.csv: missing required column: hit_rate" "$tmp/nohr.csv" -o "$tmp/bad"
mkdir -p "$tmp/bad2"
$py "$an" "$tmp/nohr.csv" -o "$tmp/bad2" 2>/dev/null
check "missing column: existing DIR left empty" '[ -z "$(ls -A "$tmp/bad2")" ]'
bad_run "missing file" 1 "nosuch.csv: no such file" "$tmp/nosuch.csv" -o "$tmp/bad"
bad_run "empty file" 1 "empty.csv: empty file" "$tmp/empty.csv" -o "$tmp/bad"
bad_run "unknown option" 2 "unrecognized arguments: --bogus" "$tmp/r.csv" -o "$tmp/bad" --bogus

# 6. A gzipped results file (how results/ keeps its studies) reads the same.
gzip -9n -c "$tmp/r.csv" > "$tmp/r.csv.gz"
$py "$an" "$tmp/r.csv.gz" -o "$tmp/outgz" >/dev/null 2>&1
check "gzip: same summary but for its title" \
  'diff <(tail -n +2 "$tmp/out/summary.md") <(tail -n +2 "$tmp/outgz/summary.md") >/dev/null'
printf 'not gzip' > "$tmp/bad.csv.gz"
bad_run "bad gzip" 1 "bad.csv.gz: not a valid gzip file" "$tmp/bad.csv.gz" -o "$tmp/bad"

check_done
