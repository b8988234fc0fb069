# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
name: realistic-rudder-hardover-stop
description: >-
  Left rudder hardover to its +30 deg travel stop at t = 12 s (the textbook hardover: the surface runs
  to its limit and stays). The right rudder must go to its own -30 deg stop to cancel it, leaving no
  rudder authority: yaw is then held by weathercock stability and the ailerons' yawing moment.
faults:
  - {channel: rudder_left, mode: hardover, shape: {type: step, start_s: 12, amplitude_deg: 30}}
