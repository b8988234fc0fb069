# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
name: realistic-rudder-hardover
description: Left rudder runs away to +10 deg at t = 12 s and stays there (a partial hardover, a third of its travel; the right rudder and the others must take over). The hardover to the stop is rudder_hardover_stop.yaml.
faults:
  - {channel: rudder_left, mode: hardover, shape: {type: step, start_s: 12, amplitude_deg: 10}}
