# expect: 11: hardover to 60 deg is beyond the stop of rudder_left (+-30 deg, the aircraft data
name: broken
plant: yf22
duration_s: 40.0
faults:
  - channel: rudder_left
    mode: hardover
    shape:
      type: step
      start_s: 10
      amplitude_deg: 60
controllers: [ndi]
