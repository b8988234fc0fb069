# expect: 6: sets initial.airspeed_kts, which vary.initial.airspeed_mps (line 5) also sets
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  initial.airspeed_mps: {grid: [30, 40]}
  initial.airspeed_kts: {grid: [80, 90]}
