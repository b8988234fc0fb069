# expect: 7: sets faults[0].mode, which vary.faults[0] (line 6) also sets
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
samples: 4
vary:
  faults[0]: {choice: [{mode: bias}, {mode: stuck}]}
  faults[0].mode: {grid: [hardover]}
