name: a
unified: {lines: 4194305k, ways: full}
