# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
name: realistic-aileron-right-stuck
description: Right aileron stuck at +5 deg from t = 12 s (needs reallocation).
faults:
  - {channel: aileron_right, mode: stuck, shape: {type: step, start_s: 12, amplitude_deg: 5}}
