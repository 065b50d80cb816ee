name: o
trace:
  scene: teapot
  depth: [5, 22]
