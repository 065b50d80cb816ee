# no name
trace:
  scene: teapot
