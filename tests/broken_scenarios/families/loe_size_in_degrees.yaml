# expect: 9: unit 'deg' does not fit mode 'loss_of_effectiveness'
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  faults[0]:
    grid:
      - {mode: bias, shape.amplitude_deg: 5}
      - mode: loss_of_effectiveness
        shape.amplitude_deg: 10
