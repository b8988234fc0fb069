# expect: 5: faults has 1 item in the base; [1] does not exist
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  faults[1].mode: {grid: [bias, stuck]}
