# assoc.yaml: beyond the thesis: associativity, replacement policies (with
# OPT as the bound), line size, traversal variants and unit counts, on the
# bunny and the dragon at depth 9 (the thesis's recommended depth),
# 1280x720, 2x2 tiles, with the thesis's cache sizes at 4096 lines per deep
# level.
#   2 scenes x 3 traversals x 3 unit counts = 18 traces;
#   6 ways x 7 policies x 2 line sizes = 84 cache points per trace.
# Run:     build/bin/sweep run sweeps/assoc.yaml -j 2 -o build/assoc.csv
# Keep:    gzip -9n < build/assoc.csv > results/beyond/results.csv.gz
# Analyse: build/bin/sweep analyze results/beyond/results.csv.gz -o results/beyond
name: assoc
trace:
  scene: [bunny, dragon]
  depth: [9]
  res: [1280x720]
  tile: [2]
  units: [1, 4, 16]
  assign: [block]
  traversal: [ordered, thesis, restart]
cache:
  preset: [thesis]
  lines: [4096]
  ways: [1, 2, 4, 8, 16, full]
  policy: [lru, plru, bitplru, fifo, random, srrip, opt]
  line_nodes: [1, 8]
responses: [hit_rate, osm_reads]
