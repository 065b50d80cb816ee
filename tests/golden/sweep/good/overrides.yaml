# Per-depth overrides in every form: words, mappings in any key order
# (stored in cachesim's key order, values normalized), single depths.
name: overrides
trace:
  scene: dragon
  depth: [9, 10]
  units: [1, 4, 16]
  assign: [block, interleave, octant]
cache:
  preset: [thesis, uniform]
  lines: [2k, 8K, 1M]
  ways: [1, 2, 8, full]
  line_nodes: [1, 8]
  levels:
    0: bypass
    1-3: infinite
    04-06:
      seed: 007
      policy: BRRIP
      ways: 4
      lines: 1k
      tag_bits: 20
    7: {kind: infinite, line_nodes: 8}
    8-8: {lines: 96, ways: 3, index: xor, data_bits: 128, line_nodes: 8}
constraints:
  - lines > ways
  - line_nodes != 8
  - units <= 4
