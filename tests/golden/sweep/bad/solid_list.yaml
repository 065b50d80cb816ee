name: s
trace:
  scene: teapot
  solid: [true, false]
