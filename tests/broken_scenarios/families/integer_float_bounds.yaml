# expect: 6: integer bounds must be integers, got [0, 10.5]
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
samples: 10
vary:
  seed: {integer: [0, 10.5]}
