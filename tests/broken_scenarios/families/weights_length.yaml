# expect: 6: gives 2 weights for 3 choices
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
samples: 10
vary:
  environment.turbulence: {choice: [none, light, moderate], weights: [1, 2]}
