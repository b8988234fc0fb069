# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_paper.yaml
name: paper-elevator-triangle
description: >
  Seed section 4.5.2 / Table 4.2: triangular additive fault on the elevator channel (both stabilators).
  The seed gives neither the peak nor the timing: peak 10 deg (a fault NDI cannot reject but the
  stabilators can cancel inside +-90 deg), 10 s rise and 10 s fall from t = 10 s.
faults:
  - channel: elevator
    mode: bias
    shape: {type: triangle, start_s: 10, rise_s: 10, fall_s: 10, amplitude_deg: 10}
reference:
  source: seed Table 4.2
  tracking_rmse:
    active-ftc: {beta_deg: 0.00004, alpha_deg: 0.0922, mu_deg: 0.000346}
    adaptive-ftc: {beta_deg: 0.0026, alpha_deg: 17.23, mu_deg: 0.0282}
    ndi: {beta_deg: 0.000343, alpha_deg: 2.4885, mu_deg: 0.00036}
  note: >
    RMSE (4.31) of beta / alpha / mu as printed in the seed; its units are not stated (degrees
    assumed), its command profile and fault timing are not given (ours: 10 s rise, 10 s fall from
    t = 10 s, bank and alpha doublets), and it has no INDI column. Its adaptive FTC is [178], ours is
    a reconstruction (aftc_flight.controllers.AdaptiveFTCController). Our elevator peak (10 deg) is our choice: the seed gives none.
