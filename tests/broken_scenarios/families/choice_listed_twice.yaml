# expect: 6: 'light' is listed twice; use weights
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
samples: 10
vary:
  environment.turbulence: {choice: [none, light, light]}
