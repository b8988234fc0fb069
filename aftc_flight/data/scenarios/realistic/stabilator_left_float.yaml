# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
name: realistic-stabilator-left-float
description: Left stabilator floats (zero hinge moment) from t = 12 s.
faults:
  - {channel: stabilator_left, mode: float, shape: {type: step, start_s: 12, amplitude: 0}}
