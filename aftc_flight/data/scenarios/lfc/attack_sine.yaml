# yaml-language-server: $schema=../../schema/scenario.schema.json
# Seed section 6.6.2, eq. (6.38): 2 sin(2 pi t) on state 3 from t = 3 s (sin(2 pi (t-3)) is the same signal).
name: lfc-attack-ii-sine
description: Scenario II of the seed (Table 6.1), single periodic FDI attack on state 3 of area 1.
plant: lfc
duration_s: 20.0
dt_s: 0.01
seed: 2
faults:
  - channel: x3
    mode: fdi
    shape: {type: sine, start_s: 3.0, amplitude: 2.0, frequency_hz: 1.0}
controllers: [lqr, resilient]
reference:
  source: seed Table 6.1
  tracking_rmse:  # the control columns: RMSE of the attacked state x3 from its zero set-point
    resilient: {x3_pu: 0.2792}
    lqr: {x3_pu: 0.7076}
  note: >
    its detection column (RMSE (6.37) of the attack estimate) is 0.1219: compare with our
    'x3: estimate RMSE [pu]' row (the same observer runs under both controllers).
