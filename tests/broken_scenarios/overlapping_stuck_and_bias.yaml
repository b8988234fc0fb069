# expect: 7: ignores what reaches it through its command (bias)
name: broken
plant: yf22
duration_s: 40.0
faults:
  - {channel: rudder_left, mode: float, shape: {type: step, start_s: 10, amplitude: 1}}
  - channel: rudder
    mode: bias
    shape: {type: triangle, start_s: 5, rise_s: 5, fall_s: 5, amplitude_deg: 10}
controllers: [ndi]
