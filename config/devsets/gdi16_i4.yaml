# DEVELOPMENT (decision) set of the 1.6 L turbo GDI I4 (issue 13, 2026-12-18).
# Role: diagnosis and every modelling / estimator choice for this engine, and the source of its
# per-engine structural 1-sigma (config/engines/gdi16_i4.yaml, model_structure_sigma_rgf).
# NOT the held-out set: the 23 test-cell points of config/cases/gdi16_i4.yaml (1000/1500/2500
# rpm x 2.0/3.5/4.5 bar NMEP at 30 deg intake advance, and the 1500 rpm / 3.5 bar phaser sweep)
# stay frozen and are only reported. These points were chosen by hand, before any of them was
# simulated, off that grid: other speeds (1250, 1750, 2000, 3000 rpm), other loads (2.5-5.5 bar
# NMEP) and other phaser positions (8-58 deg, not on the sweep's 5-deg grid at 1500 rpm);
# written at branch s6-estacc on main 6d1f0fb (`git log --diff-filter=A --
# config/devsets/gdi16_i4.yaml` finds the commit). AFR, CA50 and 10-90 as the held-out points.
defaults:
  afr: 14.6
  ca50_deg: 9.0
  burn_10_90_deg: 25.0
  exhaust_phase_deg: 0.0
cases:
  G01: {rpm: 1250, nmep_bar: 2.75, intake_phase_deg: 12.0}
  G02: {rpm: 1250, nmep_bar: 4.0, intake_phase_deg: 42.0}
  G03: {rpm: 2000, nmep_bar: 2.75, intake_phase_deg: 48.0}
  G04: {rpm: 2000, nmep_bar: 4.0, intake_phase_deg: 22.0}
  G05: {rpm: 2000, nmep_bar: 5.5, intake_phase_deg: 8.0}
  G06: {rpm: 3000, nmep_bar: 3.0, intake_phase_deg: 38.0}
  G07: {rpm: 3000, nmep_bar: 5.0, intake_phase_deg: 18.0}
  G08: {rpm: 1750, nmep_bar: 2.5, intake_phase_deg: 58.0}
  G09: {rpm: 1750, nmep_bar: 5.0, intake_phase_deg: 33.0}
  G10: {rpm: 1250, nmep_bar: 5.5, intake_phase_deg: 27.0}
