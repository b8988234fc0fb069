# expect: 5: vary.seed: expected a distribution
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  seed: 3
