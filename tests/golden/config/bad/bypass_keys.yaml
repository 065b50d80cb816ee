name: a
levels:
  4:
    kind: bypass
    ways: 4
