# yaml-language-server: $schema=../../schema/scenario.schema.json
# Seed section 6.6.3: simultaneous square-wave attacks on states 3 and 8 (ΔP_tu of areas 1 and 2).
# Amplitude, period and duty are not given in the text (Fig. 6.7 is missing): 1 pu, 4 s, 50 % [E],
# the amplitude of scenario I.
name: lfc-attack-iii-square
description: Scenario III of the seed (Table 6.1), simultaneous square-wave FDI attacks on states 3 and 8.
plant: lfc
duration_s: 20.0
dt_s: 0.01
seed: 3
faults:
  - channel: x3
    mode: fdi
    shape: {type: square, start_s: 3.0, amplitude: 1.0, period_s: 4.0, duty: 0.5}
  - channel: x8
    mode: fdi
    shape: {type: square, start_s: 3.0, amplitude: 1.0, period_s: 4.0, duty: 0.5}
controllers: [lqr, resilient]
reference:
  source: seed Table 6.1
  note: >
    the seed gives only the mean over the two attacked states: detection RMSE (6.37) 0.0952,
    attacked-state RMSE 0.3435 (resilient control) and 1.0489 (LQR); compare with the means of our
    'x3/x8: estimate RMSE' and 'attacked state rmse x3_pu/x8_pu' rows (square amplitude, period and
    duty are ours: the seed does not give them).
