name: w
trace:
  scene: teapot
  res: {w: 640, h: 480}
