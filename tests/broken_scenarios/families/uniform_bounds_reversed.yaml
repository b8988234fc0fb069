# expect: 6: lo must be below hi, got [3000, 100]
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
samples: 10
vary:
  initial.altitude_m: {uniform: [3000, 100]}
