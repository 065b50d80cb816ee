name: a
preset: naive
unified: {lines: 8192, ways: 16}
