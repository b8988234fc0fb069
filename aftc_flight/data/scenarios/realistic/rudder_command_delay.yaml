# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
# Measured (seed 7, aftc-flight compare): beta RMSE deg ndi 16.3, adaptive-ftc diverged at 21.9 s, indi 14.8,
# active-ftc 16.9: no controller copes with 0.2 s; the yaw loop goes into a rate-limited rudder limit cycle
# (rudders hit their 30 deg stops, beta error peaks 32-45 deg). The active FTC identifies the delay from the
# rudder position feedback (0.200 s at 10.8 s, step 11 of aftc_flight.controllers.active_ftc). Sweep (beta
# RMSE over 40 s; active / ndi / indi): 50 ms 1.05/0.88/4.25, 100 ms 1.90/0.91/9.30: NDI copes up to 0.1 s,
# the active FTC up to about 0.1 s with the identification (without it, it broke at 0.05 s: 5.1; 100 ms
# 8.7), INDI breaks at 0.05 s.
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
