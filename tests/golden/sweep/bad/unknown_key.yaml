name: u
trace:
  scene: teapot
  depht: [5, 6]
