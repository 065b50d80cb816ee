name: c
trace:
  scene: teapot
constraints: ["lines =< ways"]
