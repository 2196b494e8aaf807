# DEVELOPMENT (decision) set of the 0.5 L single-cylinder DI diesel (issue 13, 2026-12-18).
# Role: diagnosis and every modelling / estimator choice for this engine, and the source of its
# per-engine structural 1-sigma (config/engines/diesel05_sc.yaml, model_structure_sigma_rgf).
# NOT the held-out set: D1-D8 (config/cases/diesel05_sc.yaml, all at 1500 rpm and gimep 3 or
# 6 bar, exhaust advance 0/34/49/64 deg) stay frozen and are only reported. These points were
# chosen by hand, before any of them was simulated, off that grid: other speeds (1200, 1800,
# 2000 rpm), other loads (2.5-5 bar gimep), other exhaust advances (10-60 deg, inside the 70 deg
# authority) and back pressures; written at branch s6-estacc on main 6d1f0fb (the commit that
# added this file is its record: `git log --diff-filter=A -- config/devsets/diesel05_sc.yaml`).
# AFR follows the load as in D1-D8 (lean, 45-65); CA50 / 10-90 as D1-D8.
defaults:
  ca50_deg: 8.0
  burn_10_90_deg: 25.0
  intake_phase_deg: 0.0
cases:
  DD1: {rpm: 1200, gimep_bar: 4.5, exhaust_phase_deg: -20.0, map_bar: 1.30, pexh_bar: 1.40, afr: 50.0}
  DD2: {rpm: 1800, gimep_bar: 4.5, exhaust_phase_deg: -42.0, map_bar: 1.30, pexh_bar: 1.40, afr: 50.0}
  DD3: {rpm: 2000, gimep_bar: 3.5, exhaust_phase_deg: -56.0, map_bar: 1.15, pexh_bar: 1.30, afr: 55.0}
  DD4: {rpm: 1200, gimep_bar: 3.5, exhaust_phase_deg: -56.0, map_bar: 1.10, pexh_bar: 1.50, afr: 58.0}
  DD5: {rpm: 1800, gimep_bar: 2.5, exhaust_phase_deg: -10.0, map_bar: 1.05, pexh_bar: 1.15, afr: 65.0}
  DD6: {rpm: 2000, gimep_bar: 5.0, exhaust_phase_deg: -28.0, map_bar: 1.40, pexh_bar: 1.55, afr: 48.0}
  DD7: {rpm: 1200, gimep_bar: 2.5, exhaust_phase_deg: -42.0, map_bar: 1.05, pexh_bar: 1.70, afr: 65.0}
  DD8: {rpm: 1800, gimep_bar: 3.5, exhaust_phase_deg: -60.0, map_bar: 1.15, pexh_bar: 1.75, afr: 55.0}
