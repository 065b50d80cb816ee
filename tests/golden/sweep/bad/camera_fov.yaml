name: k
trace:
  scene: teapot
  camera:
    name: wide
    eye: [0, 0, 3]
    target: [0, 0, 0]
    up: [0, 1, 0]
    fov: 190
