# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
name: realistic-rudder-command-delay
description: >
  Link fault: the rudder command link (controller -> both rudder servos) gains a 0.2 s transport delay
  from t = 10 s to the end (24 steps at 120 Hz), in moderate turbulence with gyro noise and 20 %
  control-effectiveness model error. The surfaces receive the command sent 0.2 s earlier (they hold the
  last pre-onset command for the first 0.2 s); the controllers and their onboard actuator models do not
  know. fault_true_rudder_deg is the deflection error the delay causes. A bank doublet at 30 s excites
  the yaw axis (turn coordination) while the delay is on.
faults:
  - channel: rudder
    mode: delay
    shape: {type: step, start_s: 10, amplitude_s: 0.2}
