name: g
trace:
  scene: teapot
cache:
  levels:
    0-3: infinite
    2: bypass
