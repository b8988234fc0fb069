# expect: 5: outside the trimmable envelope
name: broken
plant: yf22
duration_s: 40.0
initial: {airspeed_kts: 20, altitude_ft: 1000}
controllers: [ndi]
