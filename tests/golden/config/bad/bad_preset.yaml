name: a
preset: thesis
