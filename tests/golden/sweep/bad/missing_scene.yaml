name: m
trace:
  depth: [5, 6]
