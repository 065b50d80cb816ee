name: a
default: bypass
l2: {lines: 0}
