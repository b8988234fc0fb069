# expect: 5: at or below the 5 m at which the yf22 runner ends a flight as crashed
name: broken
plant: yf22
duration_s: 40.0
initial: {altitude_m: 3}
controllers: [ndi]
