# yaml-language-server: $schema=../../schema/scenario.schema.json
# Base of the realistic cases: real surface limits, moderate Dryden turbulence (JSBSim Milspec),
# gyro and air-data noise, filtered-gyro angular accelerations, onboard model 20 % optimistic on
# control effectiveness (the aircraft has 1/1.2 of what the model believes).
plant: yf22
duration_s: 40.0
dt_s: 0.008333333333333333
seed: 7
initial:
  airspeed_mps: 41.0
  altitude_m: 300.0
limits:
  aileron_deg: 25
  stabilator_deg: 25
  rudder_deg: 30
  rate_dps: 250
environment:
  turbulence: moderate
sensors:
  noise: {p_dps: 0.3, q_dps: 0.3, r_dps: 0.3, alpha_deg: 0.1, beta_deg: 0.1}
  angular_accel: filtered_gyro
model_error:
  control_effectiveness: 1.2
commands:
  alpha_deg:
    - {type: constant, value: trim}
  mu_deg:
    - {type: doublet, start_s: 4, amplitude: 20, width_s: 5}
    - {type: doublet, start_s: 30, amplitude: 15, width_s: 4}
controllers: [ndi, adaptive-ftc, indi, active-ftc]
