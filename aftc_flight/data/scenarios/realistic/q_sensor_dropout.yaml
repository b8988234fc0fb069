# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
# Measured (seed 7, aftc-flight compare): alpha RMSE deg ndi 0.44, adaptive-ftc 0.58, indi 0.63,
# active-ftc 0.48 (fault-free 0.44/0.52/0.51/0.56); beta and mu unchanged; no alarm. The held q makes
# steps in the filtered-gyro pitch acceleration; the flight computer knows a sample is old (its age,
# Measured.omega_age_s), and the active FTC holds the elevator channel's NNAS and analyzer updates while q
# is stale (step 10 of aftc_flight.controllers.active_ftc). Without that hold (FDISettings.stale_settle_s
# = 0) its elevator NNAS reads the steps as an actuator fault and its compensation drives a pitch
# oscillation (alpha 3.84 deg RMSE, error up to 20-21 deg, 2 alarms). Plain NDI does not notice (alpha
# error <= 1.5 deg). With p = 0.5 nothing changes for any controller (alpha 0.43-0.57).
name: realistic-q-sensor-dropout
description: >
  Link fault: the pitch-rate gyro's link to the flight computer loses each sample with probability 0.9
  from t = 10 s to t = 30 s (the controller holds the last sample received; seeded draws), in moderate
  turbulence with gyro noise and 20 % control-effectiveness model error. The truth (true_q_dps) is not
  corrupted; sensor_fault_q_dps records the measurement error the dropout causes. The held q also feeds
  the filtered-gyro pitch acceleration the FDI and INDI use.
faults:
  - channel: q
    mode: dropout
    shape: {type: step, start_s: 10, amplitude: 0.9, end_s: 30}
