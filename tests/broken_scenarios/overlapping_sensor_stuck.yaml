# expect: 7: a stuck sensor reads one held value
name: broken
plant: yf22
duration_s: 40.0
faults:
  - {channel: alpha, mode: bias, shape: {type: step, start_s: 10, amplitude_deg: 1}}
  - {channel: alpha, mode: stuck, shape: {type: step, start_s: 12, end_s: 14, amplitude: 0}}
controllers: [ndi]
