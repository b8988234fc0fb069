# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_realistic.yaml
name: realistic-q-sensor-dropout
description: >
  Link fault: the pitch-rate gyro's link to the flight computer loses each sample with probability 0.5
  from t = 10 s to t = 30 s (the controller holds the last sample received; seeded draws), in moderate
  turbulence with gyro noise and 20 % control-effectiveness model error. The truth (true_q_dps) is not
  corrupted; sensor_fault_q_dps records the measurement error the dropout causes. The held q also feeds
  the filtered-gyro pitch acceleration the FDI and INDI use.
faults:
  - channel: q
    mode: dropout
    shape: {type: step, start_s: 10, amplitude: 0.5, end_s: 30}
