# expect: 7: the pemfc runner does not model communication links
name: broken
plant: pemfc
duration_s: 20.0
faults:
  - channel: u_h2
    mode: delay
    shape: {type: step, start_s: 5, amplitude_s: 0.1}
