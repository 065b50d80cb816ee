# The example of cachesim/config.md: two configs, a per-depth one built on
# the thesis preset and a unified one.
configs:
  - name: thesis-4096-8way
    preset: thesis:4096          # optional starting point
    default: {lines: 4096, ways: 8, policy: lru}
    levels:
      0-3: {lines: 512, ways: full}
      4: bypass
      5-9: {lines: 4096, ways: 8, policy: srrip, line_nodes: 8, index: xor, tag_bits: 32, data_bits: 16, seed: 7}
      10: infinite
    l2: {lines: 65536, ways: 16, policy: lru}
  - name: unified-8k
    unified: {lines: 8192, ways: 16}
