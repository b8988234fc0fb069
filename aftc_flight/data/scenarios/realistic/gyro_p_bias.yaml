# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
# Measured (seed 7, against the same flight without the fault): mu RMSE ndi 1.514 -> 1.516,
# adaptive-ftc 0.694 -> 0.698, indi 0.799 -> 0.820, active-ftc 0.592 -> 0.609 deg; largest true-bank
# excursion from the fault-free flight 0.15 / 0.51 / 0.66 / 0.66 deg about 0.5-0.7 s after onset.
# A constant gyro bias is benign here: mu is measured on its own and the outer loop's integral term
# absorbs it. No alarm on any channel; the active FTC's aileron NNAS estimate moves by about -0.08 deg
# (the biased p enters its onboard model's damping term): the FDI neither detects nor isolates it.
name: realistic-gyro-p-bias
description: >
  Roll-rate gyro bias of 2 deg/s from t = 10 s to the end (a sensor fault, not an actuator fault), in
  moderate turbulence with gyro noise and 20 % control-effectiveness model error. The controllers see
  the biased p; the truth (true_p_dps) is not corrupted. The seed's chapter-4 FDI watches the actuators
  only: nothing here detects or isolates a sensor fault (sensor_fault_p_dps records the injected error).
duration_s: 40.0
faults:
  - channel: p
    mode: bias
    shape: {type: step, start_s: 10, amplitude_dps: 2}
