# A small design-of-experiments session on the GM 4.2 L six (the DOE fit test uses it):
# one speed, the 2 x 2 phaser corners of config/doe/gm42_l6_small_grid.yaml at two MAPs,
# one exhaust back-pressure target. Engineering choices: 1400 rpm and the cams of case 8
# (the demo's speed); MAP 0.6 and 0.9 bar span part load; P_exh 1.05 bar is inside the
# cell's back-pressure range at this speed; 2.5 s per point = 29 cycles = 2 windows of 10
# after the step's first (rejected) window.
engine: gm42_l6
template_case: "8"
hold_s: 2.5
factorial:
  rpm: [1400]
  intake_phase_deg: [30, 50]
  exhaust_phase_deg: [40, 60]
  map_bar: [0.6, 0.9]
  p_exh_bar: [1.05]
