# Presets as starting points; the preset's text is the name unless `name`
# says otherwise (here it must: name is required).
configs:
  - name: naive
    preset: naive
  - name: thesis:1k
    preset: thesis:1k
  - name: thesis-fifo-l2
    preset: "thesis:64k"
    levels:
      3: {lines: 512, policy: fifo}
      12-20: {lines: 4096, ways: 16, policy: random, seed: 18446744073709551615}
    l2: {lines: 1M, ways: 16, index: xor}
