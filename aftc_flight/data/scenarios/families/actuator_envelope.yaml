# yaml-language-server: $schema=../../schema/family.schema.json
# Every actuator fault mode on every surface and ganged channel, across the flight envelope:
# 9 channels x 5 modes = 45 grid points, 12 random draws each (540 flights).
family: actuator-envelope
description: >-
  Clearance-style envelope of the realistic YF-22 case: every actuator fault mode (bias, stuck,
  hardover, loss of effectiveness, float) on each of the six surfaces and the three ganged channels;
  angular sizes of either sign from 1 deg up to the surface's stop (25 deg ailerons and stabilators,
  30 deg rudders), losses of effectiveness of 10-100 %; onset 0-30 s; airspeed 28-60 m/s, altitude
  100-3,000 m (log-uniform), turbulence none, light or moderate.
x-surfaces-25: &stop25 [aileron_left, aileron_right, aileron, stabilator_left, stabilator_right, elevator]
x-surfaces-30: &stop30 [rudder_left, rudder_right, rudder]
x-all: &all [aileron_left, aileron_right, aileron, stabilator_left, stabilator_right, elevator,
             rudder_left, rudder_right, rudder]
base:
  extends: ../base/yf22_realistic.yaml
  description: One actuator fault from the actuator-envelope family (its values are in the file's header).
  faults:
    - {channel: aileron, mode: bias, shape: {type: step, start_s: 12, amplitude_deg: 5}}
samples: 12
seed: 1
vary:
  faults[0]:                       # the size depends on the mode (and its range on the surface's stop)
    grid:
      - channel: {grid: *stop25}
        mode: {grid: [bias, stuck, hardover]}
        shape.amplitude_deg: {choice: [{uniform: [-25, -1]}, {uniform: [1, 25]}]}
      - channel: {grid: *stop30}
        mode: {grid: [bias, stuck, hardover]}
        shape.amplitude_deg: {choice: [{uniform: [-30, -1]}, {uniform: [1, 30]}]}
      - channel: {grid: *all}
        mode: loss_of_effectiveness
        shape.amplitude: {uniform: [0.1, 1.0]}   # fraction of effectiveness lost
      - channel: {grid: *all}
        mode: float                            # the shape gives the timing only
        shape.amplitude: 0
  faults[0].shape.start_s: {uniform: [0, 30]}
  initial.airspeed_mps: {uniform: [28, 60]}
  initial.altitude_m: {log_uniform: [100, 3000]}
  environment.turbulence: {choice: [none, light, moderate]}
