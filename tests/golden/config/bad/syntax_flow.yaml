name: a
default: {lines: 8, ways: 2
l2: bypass
