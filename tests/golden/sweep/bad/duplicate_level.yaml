name: d
trace:
  scene: teapot
cache:
  lines:
    - 512
    - 4k
    - 4096
