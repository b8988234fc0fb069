# yaml-language-server: $schema=../../schema/scenario.schema.json
# Base of the seed's chapter-4 reproductions: noise-free, exact onboard model, +-90 deg clip (seed 4.5)
plant: yf22
duration_s: 40.0
dt_s: 0.008333333333333333
seed: 1
initial:
  airspeed_mps: 41.0
  altitude_m: 300.0
  heading_deg: 0.0
limits:
  aileron_deg: 90
  stabilator_deg: 90
  rudder_deg: 90
  rate_dps: 250
environment:
  turbulence: none
sensors:
  angular_accel: ideal
commands:
  alpha_deg:
    - {type: constant, value: trim}
    - {type: doublet, start_s: 24, amplitude: 2, width_s: 4}
  mu_deg:
    - {type: doublet, start_s: 4, amplitude: 20, width_s: 5}
    - {type: doublet, start_s: 30, amplitude: 15, width_s: 4}
controllers: [ndi, adaptive-ftc, indi, active-ftc]
