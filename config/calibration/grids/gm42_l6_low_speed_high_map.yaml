# Fit and validation points where the shipped calibration under-reads at high MAP (issue 11, session 9c):
# fit points at 1200-1500 rpm, intake advance 20-46 deg, exhaust retard 50-75 deg read -1.4 % RGF on
# average above 0.9 bar and +0.7 % below 0.7 bar (docs/rtmodel.md, "Session 9b: high MAP"), and the two
# earlier validation sets have one point there (seed 1501) and none (seed 1202), so no choice could see
# it. `rgf rtmodel map --grid THIS --heldout N --seed S` draws N uniform points of this box. Engineering
# choice: the neighbourhood widened on every side (speed 1000-1800 rpm, intake 10-60, exhaust 35-85 deg)
# so that a correction which follows it is also scored around it, MAP 0.60-0.99 bar (both ends of the
# trend), P_exh requested 1.00-1.10 bar as the whole box. Fit points (seed 1804) and a validation set
# (seed 1805) with their own seeds.
engine: gm42_l6
rpm: [1000, 1800]
intake_phase_deg: [10, 60]
exhaust_phase_deg: [35, 85]
p_int_bar: [0.60, 0.99]
p_exh_bar: [1.00, 1.10]
