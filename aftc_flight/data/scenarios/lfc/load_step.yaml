# yaml-language-server: $schema=../../schema/scenario.schema.json
# Attack-free check: a 0.1 pu load step in area 1 at t = 2 s. The anomaly observer must not alarm
# (the Luenberger design of (6.19)-(6.20) ignores D ΔP_l, so the NNAS sees the load as a small residual).
name: lfc-load-step-no-attack
description: Attack-free load step (0.1 pu in area 1 at t = 2 s); no alarm allowed.
plant: lfc
duration_s: 20.0
dt_s: 0.01
seed: 4
commands:
  load_area1_pu:
    - {type: step, start_s: 2.0, amplitude: 0.1}
controllers: [lqr, resilient]
