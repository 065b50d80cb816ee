configs:
  - preset: naive
