# sweeps/: see README.md in this folder.
