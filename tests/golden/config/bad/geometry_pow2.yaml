name: a
levels:
  4:
    lines: 96
    ways: 8
