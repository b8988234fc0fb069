# expect: 5: member broken-1 (initial.airspeed_mps=90): 90 m/s is outside the trimmable envelope
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  initial.airspeed_mps: {grid: [40, 90]}
