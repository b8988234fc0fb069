# yaml-language-server: $schema=../../schema/family.schema.json
# A two-parameter grid (6 sizes x 7 airspeeds = 42 flights) for an envelope heatmap.
family: rudder-hardover-grid
description: >-
  The realistic left-rudder hardover at t = 12 s, its size from 5 deg to the 30 deg stop against the
  initial airspeed from 30 to 60 m/s; everything else as in realistic/rudder_hardover.yaml.
base: ../realistic/rudder_hardover.yaml
vary:
  faults[0].shape.amplitude_deg: {grid: [5, 10, 15, 20, 25, 30]}
  initial.airspeed_mps: {grid: [30, 35, 40, 45, 50, 55, 60]}
