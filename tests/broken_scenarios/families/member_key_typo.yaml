# expect: 5: initial.altitud_m: member broken-0 (initial.altitud_m=100): unknown key (did you mean 'altitude_m'?) (and 1 more member)
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  initial.altitud_m: {grid: [100, 200]}
