# expect: 6: 300 m/s is outside the trimmable envelope at 300 m
name: broken
plant: yf22
duration_s: 40.0
initial:
  airspeed_mps: 300
  altitude_m: 300
controllers: [ndi]
