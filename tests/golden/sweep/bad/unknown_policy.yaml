name: p
trace:
  scene: teapot
cache:
  policy: [lru, lfu]
