# expect: 5: give all five initial partial pressures or none
name: broken
plant: pemfc
duration_s: 20.0
initial:
  p_h2_atm: 1.0
