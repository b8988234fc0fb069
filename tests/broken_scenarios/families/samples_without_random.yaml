# expect: 4: vary has only grids (no random draws): 5 samples would repeat each member
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
samples: 5
vary:
  seed: {grid: [1, 2]}
