name: k
trace:
  scene: teapot
  camera:
    - {name: a, eye: [0, 0, 3], target: [0, 0, 0], up: [0, 1, 0], fov: 40}
    - default
    - {name: a, eye: [0, 0, 5], target: [0, 0, 0], up: [0, 1, 0], fov: 30}
