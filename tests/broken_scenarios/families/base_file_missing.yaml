# expect: 3: base: base file
family: broken
base: no_such_scenario.yaml
vary:
  seed: {grid: [1, 2]}
