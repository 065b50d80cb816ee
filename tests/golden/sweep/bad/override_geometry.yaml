name: g
trace:
  scene: teapot
cache:
  levels:
    0-3: infinite
    5-9: {lines: 4000, ways: 24}
