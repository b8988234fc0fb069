# expect: 5: member broken-1 (environment.turbulence=stormy): got 'stormy'; expected one of
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  environment.turbulence: {grid: [none, stormy]}
