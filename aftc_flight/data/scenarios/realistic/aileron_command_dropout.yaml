# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
# Measured (seed 7, aftc-flight compare): mu RMSE deg ndi 1.73, adaptive-ftc 2.76, indi 1.21, active-ftc
# 8.36 (all ok): the active FTC's NNAS detects the aileron mismatch (0.31 s) and compensates what is a
# link fault (mu 11.7 deg RMSE over 10-30 s, NDI 1.9); its fault analyzer declares both ailerons failed at
# 27.4 s ("neither follows the command nor the compensation"); commanded to trim, they follow once the
# link is back and are re-admitted at 30.0 s (step 9 of aftc_flight.controllers.active_ftc), so the bank
# doublet at 30 s is flown with ailerons (mu 0.71 deg from 32 s; NDI 1.89). With a permanent declaration
# (readmit_s = 0, the behaviour before) it crashed at 36.9 s. With p = 0.5 every controller is unaffected
# (mu 0.56-1.61).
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
