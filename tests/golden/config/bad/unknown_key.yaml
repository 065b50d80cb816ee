name: a
levels:
  4:
    lines: 4096
    linez: 8
