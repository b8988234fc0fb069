# expect: 8: amplitude 0) would inject nothing
name: broken
plant: lfc
duration_s: 20.0
faults:
  - channel: x3
    mode: stuck
    shape: {type: step, start_s: 5, amplitude: 0}
