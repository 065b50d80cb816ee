name: r
trace:
  scene: teapot
cache:
  lines: 4k
  policy: lru
  lines: 8k
