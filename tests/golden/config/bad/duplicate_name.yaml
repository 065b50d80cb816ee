configs:
  - name: a
    preset: naive
  - name: b
    preset: naive
  - name: a
    preset: naive
