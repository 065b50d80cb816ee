name: a
default: {lines: 64, line_nodes: 2}
