# expect: 8: bias of 1e+06 deg is larger than the full travel of aileron_left (50 deg
name: broken
plant: yf22
duration_s: 40.0
faults:
  - channel: aileron
    mode: bias
    shape: {type: step, start_s: 10, amplitude_deg: 1.0e6}
controllers: [ndi]
