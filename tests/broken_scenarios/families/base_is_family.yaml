# expect: 3: is a family file; a family's base is a scenario
family: broken
base: unknown_top_key.yaml
vary:
  seed: {grid: [1, 2]}
