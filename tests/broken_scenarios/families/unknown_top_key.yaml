# expect: 4: vary_keys: unknown key (did you mean 'vary'?)
family: broken
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary_keys:
  seed: {grid: [1, 2]}
