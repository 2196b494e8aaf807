# 1.6 L turbo homogeneous GDI I4 (docs/method.md section 3): nine speed-load points
# (1000/1500/2500 rpm x 2.0/3.5/4.5 bar NMEP, source) and an intake-phaser sweep.
# EC: the intake phaser position of the nine points (30 deg advance), the sweep at
# 1500 rpm / 3.5 bar in 5-deg steps over the 65-deg authority; AFR 14.6 (stoichiometric),
# CA50 9 deg, 10-90 25 deg. No MAP target: the throttle (or boost) sets the NMEP.
defaults:
  afr: 14.6
  ca50_deg: 9.0
  burn_10_90_deg: 25.0
  exhaust_phase_deg: 0.0
cases:
  "1000_2.0": {rpm: 1000, nmep_bar: 2.0, intake_phase_deg: 30.0}
  "1000_3.5": {rpm: 1000, nmep_bar: 3.5, intake_phase_deg: 30.0}
  "1000_4.5": {rpm: 1000, nmep_bar: 4.5, intake_phase_deg: 30.0}
  "1500_2.0": {rpm: 1500, nmep_bar: 2.0, intake_phase_deg: 30.0}
  "1500_3.5": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 30.0}
  "1500_4.5": {rpm: 1500, nmep_bar: 4.5, intake_phase_deg: 30.0}
  "2500_2.0": {rpm: 2500, nmep_bar: 2.0, intake_phase_deg: 30.0}
  "2500_3.5": {rpm: 2500, nmep_bar: 3.5, intake_phase_deg: 30.0}
  "2500_4.5": {rpm: 2500, nmep_bar: 4.5, intake_phase_deg: 30.0}
  "sweep_ip00": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 0.0}
  "sweep_ip05": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 5.0}
  "sweep_ip10": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 10.0}
  "sweep_ip15": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 15.0}
  "sweep_ip20": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 20.0}
  "sweep_ip25": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 25.0}
  "sweep_ip30": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 30.0}
  "sweep_ip35": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 35.0}
  "sweep_ip40": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 40.0}
  "sweep_ip45": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 45.0}
  "sweep_ip50": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 50.0}
  "sweep_ip55": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 55.0}
  "sweep_ip60": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 60.0}
  "sweep_ip65": {rpm: 1500, nmep_bar: 3.5, intake_phase_deg: 65.0}
