# Denser fit points where the demo runs (config/nodes/demo.yaml: 1400 rpm, MAP 0.90 bar, intake
# advance 32-52 deg, exhaust retard 61 deg): a box around it for `--heldout N --seed S` random
# points. Fit points only: the demo's own three points are never fitted (they are the check,
# tools/rtmodel_demo_check.py). Engineering choice: +/-200 rpm, intake 25-60, exhaust 50-72 deg,
# MAP 0.80-0.99 bar, P_exh requested 1.00-1.05 bar.
engine: gm42_l6
rpm: [1200, 1600]
intake_phase_deg: [25, 60]
exhaust_phase_deg: [50, 72]
p_int_bar: [0.80, 0.99]
p_exh_bar: [1.00, 1.05]
