name: a
levels:
  18-21: bypass
