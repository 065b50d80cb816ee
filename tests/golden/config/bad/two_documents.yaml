name: a
default: bypass
---
name: b
default: bypass
