# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
# Measured (seed 7, aftc-flight compare): mu RMSE deg ndi 1.73, adaptive-ftc 2.76, indi 1.21 (all ok);
# active-ftc crashed at 36.9 s: its NNAS detects the aileron mismatch (0.31 s), its fault analyzer declares
# both ailerons failed at 27.4 s ("neither follows the command nor the compensation"), and they stay
# removed from the allocation after the link recovers at 30 s; the bank doublet at 30 s is then flown
# without ailerons. With p = 0.5 every controller is unaffected (mu 0.56-1.61).
name: realistic-aileron-command-dropout
description: >
  Link fault: the aileron command link (controller -> both aileron servos) loses each command sample
  with probability 0.9 from t = 10 s to t = 30 s (one draw per step for both ailerons; the servos hold
  the last command received; seeded draws), in moderate turbulence with gyro noise and 20 %
  control-effectiveness model error. The controllers and their onboard actuator models do not know;
  fault_true_aileron_deg is the deflection error the held commands cause.
faults:
  - channel: aileron
    mode: dropout
    shape: {type: step, start_s: 10, amplitude: 0.9, end_s: 30}
