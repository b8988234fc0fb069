# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
name: realistic-elevator-triangle
description: Elevator triangle, peak 6 deg over 10 s rise / 10 s fall from t = 10 s.
faults:
  - {channel: elevator, mode: bias, shape: {type: triangle, start_s: 10, rise_s: 10, fall_s: 10, amplitude_deg: 6}}
