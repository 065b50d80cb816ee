# cachesim/: see README.md in this folder.
