# The smallest sweep: one scene, every other factor at its default.
name: minimal
trace:
  scene: bunny
