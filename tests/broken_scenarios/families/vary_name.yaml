# expect: 5: vary.name: cannot be varied: the family names its members
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  name: {grid: [a, b]}
