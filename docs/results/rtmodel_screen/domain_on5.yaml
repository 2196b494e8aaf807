engine: gm42_l6
rpm: [1000, 1500, 2000, 2500, 3000]
intake_phase_deg: [0, 90]
exhaust_phase_deg: [0, 100]
p_int_bar: [0.30, 0.99]
p_exh_bar: [1.00, 1.10]
