# Dense fit points where the real-time model loses coverage (issue 11 item 3, session 7): large valve
# overlap, high residual. On the 80 validation points of seed 1202 every point the shipped calibration
# flagged for lack of support had a threshold overlap (IVO before + EVC after TDC) of 113-195 deg and
# true RGF 33-84 %, at MAP 44-98 kPa; of the fit maps' points at such overlap most do not run below
# about 0.45 bar. `rgf rtmodel map --grid THIS --heldout N --seed S` draws N uniform points of the whole
# running-domain box (config/calibration/grids/gm42_l6_domain.yaml) and keeps those with overlap_deg in
# the range below (a draw outside it is discarded). Engineering choices: overlap 115-220 deg (the whole
# upper end), P_int 0.45-0.99 bar; speed, phasers and P_exh as the whole box. Fit points only.
engine: gm42_l6
rpm: [1000, 3000]
intake_phase_deg: [0, 90]
exhaust_phase_deg: [0, 100]
p_int_bar: [0.45, 0.99]
p_exh_bar: [1.00, 1.10]
overlap_deg: [115, 220]
