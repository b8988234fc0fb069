# expect: ../bases/bad_base.yaml:4: unknown key
family: broken
base: ../bases/bad_base.yaml
vary:
  seed: {grid: [1, 2]}
