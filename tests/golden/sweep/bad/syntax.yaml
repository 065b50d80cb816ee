name: s
trace: {scene: [teapot, bunny}
