# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
name: realistic-aileron-bias-step
description: Aileron channel bias step of 5 deg at t = 12 s, held.
faults:
  - {channel: aileron, mode: bias, shape: {type: step, start_s: 12, amplitude_deg: 5}}
