# Mapping grid of the shipped calibration config/calibration/gm42_l6_demo.json (used by the
# demo and the rtmodel node): the simulated multi-cylinder test cell (1-D wave action) as the
# data source, as in the paper
# (docs/method.md section 6: a detailed simulation). A coarse version of the paper's grid sized for
# 2 cores (1000 points, about 2-5 s each): engineering choices (EC), not from the source:
#  - speeds 1000-3000 rpm in 500 rpm steps (the paper: 500-3200 in 11 steps);
#  - intake advance in 20 deg and exhaust retard in 25 deg steps (the paper: 5 deg);
#  - P_int 0.3-0.99 bar in 5 steps (the paper: 0.07-0.99); below 0.3 bar a fired SI engine
#    is not operated at these overlaps;
#  - P_exh 1.0 and 1.1 bar (the paper: 1.0 only): a test cell's exhaust manifold sits a few
#    kPa above ambient, and a single value would flag every real input as out of range.
# Cams, AFR and burn are those of GM case 8 (rtmodel.sources.TestCellSource).
engine: gm42_l6
rpm: [1000, 1500, 2000, 2500, 3000]                       # rev/min
intake_phase_deg: [0, 20, 40, 60, 80]                     # intake cam advance from park, crank deg
exhaust_phase_deg: [0, 25, 50, 75]                        # exhaust cam retard from park, crank deg
p_int_bar: [0.3, 0.5, 0.7, 0.85, 0.99]                    # intake (manifold) pressure, bar (converted to Pa)
p_exh_bar: [1.0, 1.1]                                     # exhaust pressure, bar
