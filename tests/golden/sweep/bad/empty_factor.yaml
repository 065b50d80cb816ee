name: e
trace:
  scene: teapot
  tile: []
