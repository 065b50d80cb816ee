name: a
default: {lines: 8, ways: 16}
