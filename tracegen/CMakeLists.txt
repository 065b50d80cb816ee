# tracegen/: see README.md in this folder.
