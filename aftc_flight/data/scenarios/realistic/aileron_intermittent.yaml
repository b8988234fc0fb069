# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
name: realistic-aileron-intermittent
description: Intermittent 6 deg aileron-channel bias (mean on 1.5 s, mean off 2 s) from t = 10 s.
faults:
  - {channel: aileron, mode: bias, shape: {type: intermittent, start_s: 10, amplitude_deg: 6, mean_on_s: 1.5, mean_off_s: 2.0}}
