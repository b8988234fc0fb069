# expect: 7: sets shape.amplitude_deg, which this case also sets as shape
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  faults[0]:
    grid:
      - {shape: {type: step, start_s: 3, amplitude_deg: 4}, shape.amplitude_deg: 5}
