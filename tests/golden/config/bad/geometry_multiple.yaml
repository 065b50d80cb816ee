name: a
levels:
  5-9: {lines: 4000, ways: 24}
