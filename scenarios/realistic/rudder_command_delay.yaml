# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
# Measured (seed 7, aftc-flight compare): beta/alpha/mu RMSE deg ndi 16.3/1.13/7.95, adaptive-ftc diverged
# at 21.9 s, indi 14.8/2.99/7.50, active-ftc 18.2/1.67/7.07: no controller copes with 0.2 s; the yaw loop
# goes into a rate-limited rudder limit cycle (rudders hit their 30 deg stops, beta error peaks 32-45 deg). Sweep (beta RMSE after 10 s): ndi copes up to 0.1 s (0.89)
# and breaks at 0.15 s (12.1); indi, adaptive-ftc and active-ftc break already at 0.05 s (4.9, 3.1, 5.9;
# 0.74-0.81 at 0.025 s). The active FTC's NNAS detects the delay (rudder alarm 0.17 s after the deflection
# error appears; 0.58 s at 0.05 s delay) and its compensation of the apparent rudder fault is what
# destabilises it relative to plain NDI (same control law without the compensation).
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
