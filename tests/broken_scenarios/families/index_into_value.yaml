# expect: 5: duration_s is float 40.0 in the base, not a mapping
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  duration_s.max: {grid: [10, 20]}
