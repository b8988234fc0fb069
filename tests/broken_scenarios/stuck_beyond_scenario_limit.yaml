# expect: 9: stuck to 30 deg is beyond the stop of stabilator_left (+-20 deg, limits.stabilator_deg)
name: broken
plant: yf22
duration_s: 40.0
limits: {stabilator_deg: 20}
faults:
  - channel: elevator
    mode: stuck
    shape: {type: step, start_s: 10, amplitude_deg: 30}
controllers: [ndi]
