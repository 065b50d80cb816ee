name: a
default:
  lines: 8
  ways: 2
  lines: 16
