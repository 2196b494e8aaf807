# Dense fit points at small valve overlap (issue 11 item 3, session 7): threshold overlap (IVO before +
# EVC after TDC) below 90 deg, where the smooth form without the correction was high by about +1 % RGF
# on almost every validation point. `rgf rtmodel map --grid THIS --heldout N --seed S` draws N uniform
# points of the whole running-domain box (config/calibration/grids/gm42_l6_domain.yaml) and keeps those
# with overlap_deg in the range below (about a quarter of the box); speed and pressures as the whole
# box. Fit points only.
engine: gm42_l6
rpm: [1000, 3000]
intake_phase_deg: [0, 90]
exhaust_phase_deg: [0, 100]
p_int_bar: [0.30, 0.99]
p_exh_bar: [1.00, 1.10]
overlap_deg: [0, 90]
