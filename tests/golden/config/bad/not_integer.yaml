name: a
default: {lines: 4096.0}
