# expect: 9: hardover on aileron_right overlaps faults[0] (stuck on aileron) on aileron_right from 15 s to 20 s
name: broken
plant: yf22
duration_s: 40.0
faults:
  - channel: aileron
    mode: stuck
    shape: {type: step, start_s: 10, end_s: 20, amplitude_deg: 0}
  - channel: aileron_right
    mode: hardover
    shape: {type: step, start_s: 15, amplitude_deg: 20}
controllers: [ndi]
