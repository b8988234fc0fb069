# expect: 4: a run holds at most 1,000,000 steps
name: broken
plant: yf22
duration_s: 1e7
controllers: [ndi]
