# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
name: realistic-rudder-loe
description: Rudder loses 60 % of its effectiveness at t = 12 s.
faults:
  - {channel: rudder, mode: loss_of_effectiveness, shape: {type: step, start_s: 12, amplitude: 0.6}}
