# yaml-language-server: $schema=../../schema/scenario.schema.json
# Seed section 5.5.1: step faults in both valves (H2 and O2) under the load profile.
# The seed's Fig. 5.3 (load) and Fig. 5.4 (fault) are missing from the text: the profile and the
# fault sizes below are estimates [E]. Current density 0.4 -> 0.7 -> 0.5 -> 0.8 A/cm^2 on 232 cm^2;
# +0.1 pu (10 % of full-scale flow, the size Algorithm 1 calls a remaining fault) on both valves.
name: pemfc-valve-step-faults
description: Step faults of +0.1 pu in the H2 and O2 valves at t = 4 s, load steps at 2, 10 and 15 s.
plant: pemfc
duration_s: 20.0
dt_s: 0.01
seed: 11
commands:
  i_load_a:
    - {type: constant, value: 92.8}
    - {type: step, start_s: 2.0, amplitude: 69.6, end_s: 10.0}
    - {type: step, start_s: 10.0, amplitude: 23.2, end_s: 15.0}
    - {type: step, start_s: 15.0, amplitude: 92.8}
  p_h2_ref_atm:
    - {type: constant, value: 3.0}
  p_o2_ref_atm:
    - {type: constant, value: 0.3}   # not the seed's 3 atm: see pemfc_runner.DEFAULT_REF_ATM
faults:
  - channel: u_h2
    mode: bias
    shape: {type: step, start_s: 4.0, amplitude: 0.1}
  - channel: u_o2
    mode: bias
    shape: {type: step, start_s: 4.0, amplitude: 0.1}
controllers: [fbl, active-ftc]
