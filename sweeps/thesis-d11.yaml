# thesis-d11.yaml: the thesis's design at our depth 11 alone, which is the
# thesis's depth 10 (results/thesis/REPORT.md: the thesis's depth d is our
# d + 1), so that its "above 75% at depth 10" finding has a counterpart.
#   4 scenes x 4 tile sizes x 4 deep-level sizes x 5 resolutions, one unit:
#   80 traces, 320 design points.
# Run: build/bin/sweep run sweeps/thesis-d11.yaml -j 2 -o results/thesis/depth11.csv
name: thesis-d11
trace:
  scene: [teapot, bunny, dragon, armadillo]
  depth: [11]
  tile: [2, 10, 20, 40]
  res: [640x480, 800x600, 1280x720, 1920x1080, 3200x1800]
  units: [1]
  assign: [block]
  traversal: [ordered]
  precision: [double]
cache:
  preset: [thesis]
  lines: [512, 4096, 32768, 262144]
  ways: [full]
  policy: [lru]
responses: [hit_rate, osm_reads]
