# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_paper.yaml
name: paper-rudder-triangle
description: >
  Seed section 4.5.3 / Table 4.3: triangular additive fault on the rudder, peak 1 rad (57.3 deg) as in
  the seed; timing not given: 10 s rise and 10 s fall from t = 10 s.
faults:
  - channel: rudder
    mode: bias
    shape: {type: triangle, start_s: 10, rise_s: 10, fall_s: 10, amplitude_rad: 1.0}
reference:
  source: seed Table 4.3
  tracking_rmse:
    active-ftc: {beta_deg: 0.0201, alpha_deg: 0.1036, mu_deg: 0.0033}
    adaptive-ftc: {beta_deg: 0.0998, alpha_deg: 17.51, mu_deg: 0.143}
    ndi: {beta_deg: 5.9077, alpha_deg: 0.109, mu_deg: 11.35}
  note: >
    RMSE (4.31) of beta / alpha / mu as printed in the seed; its units are not stated (degrees
    assumed), its command profile and fault timing are not given (ours: 10 s rise, 10 s fall from
    t = 10 s, bank and alpha doublets), and it has no INDI column. Its adaptive FTC is [178], ours is
    a reconstruction (aftc_flight.controllers.AdaptiveFTCController).
