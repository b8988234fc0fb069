# yaml-language-server: $schema=../../schema/scenario.schema.json
# Not in the seed (all its runs are noise-free): scenario I with 0.01 pu white noise on every
# measured state (PMU-like noise level [E]), to check the anomaly detector does not need a clean signal.
extends: attack_step.yaml
name: lfc-attack-i-step-noisy
description: Scenario I (1 pu step on state 3 at 3 s) with 0.01 pu 1-sigma measurement noise on all states.
seed: 21
sensors:
  noise: {x1: 0.01, x2: 0.01, x3: 0.01, x4: 0.01, x5: 0.01, x6: 0.01, x7: 0.01, x8: 0.01, x9: 0.01, x10: 0.01}
