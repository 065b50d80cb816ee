name: a
default: bypass
level: {4: bypass}
