# expect: 5: bad key path 'faults[0.mode'
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  faults[0.mode: {grid: [bias, stuck]}
