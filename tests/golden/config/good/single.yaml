# One config at top level, block style, keys in any order.  data_bits
# follows line_nodes (16 bits a node) unless given.
levels:
  0: {lines: 1}
  1-3: infinite
  4-20:
    kind: cache
    lines: 2k
    ways: 4
    line_nodes: 8
    policy: DRRIP
    tag_bits: 0
name: sibling-lines
