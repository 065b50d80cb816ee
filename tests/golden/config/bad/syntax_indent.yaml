configs:
  - name: a
    default: bypass
   levels: {}
