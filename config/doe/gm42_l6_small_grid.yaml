# Table axes of the calibration fitted from the gm42_l6_small DOE session
# (`rgf rtmodel fit --from-bags BAG --grid config/doe/gm42_l6_small_grid.yaml`).
engine: gm42_l6
rpm: [1400]
intake_phase_deg: [30, 50]
exhaust_phase_deg: [40, 60]
p_int_bar: [0.6, 0.9]
p_exh_bar: [1.05]
