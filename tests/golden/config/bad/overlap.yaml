name: a
levels:
  0-3: infinite
  4-9: bypass
  9-12: {lines: 8}
