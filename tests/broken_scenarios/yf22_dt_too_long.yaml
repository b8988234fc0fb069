# expect: 5: the yf22 runner flies steps of at most 0.05 s
name: broken
plant: yf22
duration_s: 40.0
dt_s: 0.1
controllers: [ndi]
