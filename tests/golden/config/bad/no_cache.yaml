name: lonely
l2: {lines: 8}
