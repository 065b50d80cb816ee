# demo.yaml: a sweep small enough for a minute: two scenes at depths 6 and
# 7, 320x240, two tile sizes and two cache sizes (16 points over 8 traces).
# Run: build/bin/sweep run sweeps/demo.yaml -j 2 -o demo.csv
name: demo
trace:
  scene: [bunny, teapot]
  depth: [6, 7]
  res: [320x240]
  tile: [2, 10]
cache:
  preset: [thesis]
  lines: [64, 512]
responses: [hit_rate, osm_reads]
