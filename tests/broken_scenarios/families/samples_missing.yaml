# expect: 1: samples: required key is missing: vary has a random distribution
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  faults[0].shape.start_s: {uniform: [5, 30]}
