# expect: 2: family: 'two words' may only contain letters
family: two words
base: ../../../scenarios/realistic/aileron_bias_step.yaml
vary:
  seed: {grid: [1, 2]}
