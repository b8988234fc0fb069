# expect: 4: a run holds at most 1,000,000 steps
name: broken
plant: pemfc
duration_s: 20.0
dt_s: 0.00001
