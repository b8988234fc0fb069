# expect: 7: log_uniform needs 0 < lo
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
samples: 10
vary:
  initial.altitude_m:
    log_uniform: [0, 3000]
