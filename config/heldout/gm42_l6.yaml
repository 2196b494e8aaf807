# Held-out GM 4.2 L operating points (issue 13): off the Table 1 grid (other speeds, loads and
# phaser positions). TEST SET: no modelling or estimator choice may look at these points; they
# are only run and reported (rgf intrinsic --cases-file config/heldout/gm42_l6.yaml). Frozen as
# written; the commit that froze them is recorded in config/heldout/manifest.yaml. Chosen by
# hand to spread over the phaser authority, 900-3500 rpm and MAP 0.35-0.95 bar before any of
# them was simulated. Fuel follows air at AFR 14.5; burn as the 26 cases.
defaults:
  intake_cam: eivc
  exhaust_cam: standard
  afr: 14.5
  ca50_deg: 9.0
  burn_10_90_deg: 30.0
cases:
  h01: {mode: EIVC+DICP, rpm: 900, map_bar: 0.55, intake_phase_deg: 40.0, exhaust_phase_deg: 30.0}
  h02: {mode: EIVC+DICP, rpm: 900, map_bar: 0.80, intake_phase_deg: 60.0, exhaust_phase_deg: 50.0}
  h03: {mode: EIVC+DICP, rpm: 1200, map_bar: 0.45, intake_phase_deg: 20.0, exhaust_phase_deg: 10.0}
  h04: {mode: EIVC+DICP, rpm: 1200, map_bar: 0.70, intake_phase_deg: 55.0, exhaust_phase_deg: 60.0}
  h05: {mode: EIVC+DICP, rpm: 1200, map_bar: 0.95, intake_phase_deg: 35.0, exhaust_phase_deg: 20.0}
  h06: {mode: EIVC+DICP, rpm: 1800, map_bar: 0.40, intake_phase_deg: 45.0, exhaust_phase_deg: 40.0}
  h07: {mode: EIVC+DICP, rpm: 1800, map_bar: 0.65, intake_phase_deg: 25.0, exhaust_phase_deg: 70.0}
  h08: {mode: EIVC+DICP, rpm: 1800, map_bar: 0.85, intake_phase_deg: 65.0, exhaust_phase_deg: 55.0}
  h09: {mode: EIVC+DICP, rpm: 2200, map_bar: 0.50, intake_phase_deg: 30.0, exhaust_phase_deg: 25.0}
  h10: {mode: EIVC+DICP, rpm: 2200, map_bar: 0.75, intake_phase_deg: 50.0, exhaust_phase_deg: 80.0}
  h11: {mode: EIVC+DICP, rpm: 2200, map_bar: 0.92, intake_phase_deg: 15.0, exhaust_phase_deg: 15.0}
  h12: {mode: EIVC+DICP, rpm: 2800, map_bar: 0.55, intake_phase_deg: 40.0, exhaust_phase_deg: 60.0}
  h13: {mode: EIVC+DICP, rpm: 2800, map_bar: 0.80, intake_phase_deg: 60.0, exhaust_phase_deg: 35.0}
  h14: {mode: EIVC+DICP, rpm: 3500, map_bar: 0.60, intake_phase_deg: 30.0, exhaust_phase_deg: 45.0}
  h15: {mode: EIVC+DICP, rpm: 3500, map_bar: 0.90, intake_phase_deg: 45.0, exhaust_phase_deg: 70.0}
  h16: {mode: NVO, rpm: 1500, map_bar: 0.38, intake_phase_deg: -20.0, exhaust_phase_deg: -20.0}
  h17: {mode: NVO, rpm: 1000, map_bar: 0.45, intake_phase_deg: -40.0, exhaust_phase_deg: -30.0}
  h18: {mode: DECP, rpm: 1600, map_bar: 0.50, intake_phase_deg: 10.0, exhaust_phase_deg: 90.0}
  h19: {mode: DECP, rpm: 1300, map_bar: 0.60, intake_phase_deg: 0.0, exhaust_phase_deg: 85.0}
  h20: {mode: DICP_conventional, rpm: 1700, map_bar: 0.45, intake_phase_deg: 30.0, exhaust_phase_deg: 10.0, intake_cam: conventional}
  h21: {mode: DICP_conventional, rpm: 2400, map_bar: 0.70, intake_phase_deg: 10.0, exhaust_phase_deg: 30.0, intake_cam: conventional}
  h22: {mode: DICP_conventional, rpm: 1100, map_bar: 0.35, intake_phase_deg: 50.0, exhaust_phase_deg: 0.0, intake_cam: conventional}
  h23: {mode: EIVC+DICP, rpm: 3000, map_bar: 0.45, intake_phase_deg: 20.0, exhaust_phase_deg: 0.0}
  h24: {mode: EIVC+DICP, rpm: 2000, map_bar: 0.95, intake_phase_deg: 70.0, exhaust_phase_deg: 90.0}
