# The example of sweeps/sweep.md: the thesis's design space over the four
# catalogue scenes.
name: thesis
trace:
  scene: [teapot, bunny, dragon, armadillo]
  depth: [5, 6, 7, 8, 9, 10]
  res: [640x480, 1920x1080]
  tile: [2, 10, 20, 40]
  units: [1]
  assign: [block]
  traversal: [ordered]
  precision: [double]
  camera:
    - default
    - {name: front, eye: [0, 0, 3], target: [0, 0, 0], up: [0, 1, 0], fov: 40}
    - {name: top, ortho: 2.5, eye: [0, 3, 0], target: [0, 0, 0], up: [0, 0, -1]}
  solid: false
cache:
  preset: [thesis]
  lines: [512, 4096, 32k, 256k]
  ways: [full]
  policy: [lru]
  line_nodes: [1]
  index: [low]
  levels:
    "0-3": infinite
responses: [hit_rate, osm_reads]
constraints: ["lines >= ways"]
