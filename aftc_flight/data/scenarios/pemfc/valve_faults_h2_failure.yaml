# yaml-language-server: $schema=../../schema/scenario.schema.json
# Seed section 5.5.2: the step faults of scenario 1 plus a short-circuit failure of the H2 valve from
# t = 8 s to the end. We model the short circuit as a hard-over to full scale (the shorted driver
# opens the valve fully) [E: the seed does not say which way the valve fails].
extends: valve_step_faults.yaml
name: pemfc-valve-faults-h2-failure
description: Scenario 1 plus a hard-over (short-circuit) failure of the H2 valve from t = 8 s.
seed: 12
faults:
  - channel: u_h2
    mode: bias
    shape: {type: step, start_s: 4.0, amplitude: 0.1}
  - channel: u_o2
    mode: bias
    shape: {type: step, start_s: 4.0, amplitude: 0.1}
  - channel: u_h2
    mode: hardover
    shape: {type: step, start_s: 8.0, amplitude: 1.0}
