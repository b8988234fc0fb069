# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
# Measured (seed 7, aftc-flight compare): beta/alpha/mu RMSE deg ndi 16.3/1.13/7.95, adaptive-ftc diverged
# at 21.9 s, indi 14.8/2.99/7.50, active-ftc 16.8/1.34/6.55: no controller copes with 0.2 s; the yaw loop
# goes into a rate-limited rudder limit cycle (rudders hit their 30 deg stops, beta error peaks 32-45 deg).
# The active FTC identifies the delay from the rudder position feedback (0.208 s at 10.5 s, step 11 of
# aftc_flight.controllers.active_ftc). Sweep (beta RMSE over 40 s; active / ndi / indi): 25 ms 0.77/0.88/0.77,
# 50 ms 0.82/0.88/4.25, 75 ms 1.15/0.88/7.13, 100 ms 1.60/0.91/9.30, 150 ms 12.1/10.5/13.1: NDI copes up to
# 0.1 s, the active FTC up to about 0.1 s with the identification (without it, it broke at 0.05 s: 5.1),
# INDI breaks at 0.05 s.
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
