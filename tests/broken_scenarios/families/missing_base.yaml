# expect: 1: base: required key is missing
family: broken
vary:
  seed: {grid: [1, 2]}
