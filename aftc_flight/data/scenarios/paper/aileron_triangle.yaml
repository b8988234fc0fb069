# yaml-language-server: $schema=../../schema/scenario.schema.json
extends: ../base/yf22_paper.yaml
name: paper-aileron-triangle
description: >
  Seed section 4.5.1 / Table 4.1: triangular additive fault on the aileron channel, peak 55 deg
  (timing not given in the seed: 10 s rise, 10 s fall from t = 10 s), bank doublets and an alpha doublet.
faults:
  - channel: aileron
    mode: bias
    shape: {type: triangle, start_s: 10, rise_s: 10, fall_s: 10, amplitude_deg: 55}
reference:
  source: seed Table 4.1
  tracking_rmse:
    active-ftc: {beta_deg: 0.0061, alpha_deg: 0.1036, mu_deg: 0.0208}
    adaptive-ftc: {beta_deg: 0.0956, alpha_deg: 17.58, mu_deg: 2.0746}
    ndi: {beta_deg: 14.615, alpha_deg: 14.7, mu_deg: 491.04}
  note: >
    RMSE (4.31) of beta / alpha / mu as printed in the seed; its units are not stated (degrees
    assumed), its command profile and fault timing are not given (ours: 10 s rise, 10 s fall from
    t = 10 s, bank and alpha doublets), and it has no INDI column. Its adaptive FTC is [178], ours is
    a reconstruction (aftc_flight.controllers.AdaptiveFTCController).
