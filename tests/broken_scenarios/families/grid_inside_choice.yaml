# expect: 8: a grid cannot sit inside a choice
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
samples: 10
vary:
  faults[0]:
    choice:
      - {mode: bias, shape.amplitude_deg: {grid: [1, 2]}}
