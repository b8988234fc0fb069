# expect: 6: vary.initial.airspeed_mps: unknown distribution 'normal'
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
samples: 10
vary:
  initial.airspeed_mps: {normal: [40, 5]}
