# expect: 5: member broken-1 (faults[0].shape.amplitude_deg=60): bias of 60 deg is larger than the full travel
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  faults[0].shape.amplitude_deg: {grid: [10, 60]}
