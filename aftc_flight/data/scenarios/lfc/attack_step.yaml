# yaml-language-server: $schema=../../schema/scenario.schema.json
# Seed section 6.6.1, eq. (6.36): false data of 1 pu on state 3 (governor valve ΔP_tu of area 1) from t = 3 s.
name: lfc-attack-i-step
description: >
  Scenario I of the seed (Table 6.1): single non-periodic FDI attack, alpha_13 = 1 pu for t >= 3 s.
  No load change, so the attack-free trajectory is the zero set-point.
plant: lfc
duration_s: 20.0
dt_s: 0.01
seed: 1
faults:
  - channel: x3
    mode: fdi
    shape: {type: step, start_s: 3.0, amplitude: 1.0}
controllers: [lqr, resilient]
reference:
  source: seed Table 6.1
  tracking_rmse:  # the control columns: RMSE of the attacked state x3 from its zero set-point
    resilient: {x3_pu: 0.3144}
    lqr: {x3_pu: 0.9603}
  note: >
    its detection column (RMSE (6.37) of the attack estimate) is 0.0681: compare with our
    'x3: estimate RMSE [pu]' row (the same observer runs under both controllers).
