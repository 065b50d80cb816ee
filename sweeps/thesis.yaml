# thesis.yaml: the thesis's full design of experiments (section 7).
#   4 scenes x 6 depths x 4 tile sizes x 4 deep-level sizes x 5 resolutions,
#   one execution unit, ordered traversal, double precision, default camera:
#   480 traces, 1920 design points.  The buddha is not packaged in Debian;
#   armadillo stands in for it.
# Run:     build/bin/sweep run sweeps/thesis.yaml -j 2 -o build/thesis.csv
# Keep:    gzip -9n < build/thesis.csv > results/thesis/results.csv.gz
# Analyse: build/bin/sweep analyze results/thesis/results.csv.gz -o results/thesis
name: thesis
trace:
  scene: [teapot, bunny, dragon, armadillo]
  depth: [5, 6, 7, 8, 9, 10]
  tile: [2, 10, 20, 40]
  res: [640x480, 800x600, 1280x720, 1920x1080, 3200x1800]
  units: [1]
  assign: [block]
  traversal: [ordered]
  precision: [double]
cache:
  preset: [thesis]            # depths 1-3 with 8, 64, 512 lines; deeper: `lines`
  lines: [512, 4096, 32768, 262144]
  ways: [full]
  policy: [lru]
responses: [hit_rate, osm_reads]
