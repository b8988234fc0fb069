# expect: 9: member broken-0 (seed=1): hardover to 40 deg is beyond the stop of rudder_left
family: broken
base:
  extends: ../../../scenarios/base/yf22_realistic.yaml
  name: overridden-by-the-family
  faults:
    - channel: rudder_left
      mode: hardover
      shape: {type: step, start_s: 12, amplitude_deg: 40}
vary:
  seed: {grid: [1, 2]}
