# Validation points of the 0.5 L single-cylinder DI diesel (docs/method.md section 3), 1500 rpm.
# source: GIMEP, exhaust cam advance, P_int, P_exh (absolute). The advance is applied as a
# negative exhaust retard (ARCHITECTURE: exhaust_phase_deg = retard). EC: AFR used for the
# burned-gas composition (estimated from the load; the fuel controller sets the real one),
# CA50 and 10-90 duration.
defaults:
  rpm: 1500
  ca50_deg: 8.0
  burn_10_90_deg: 25.0
  intake_phase_deg: 0.0
cases:
  D1: {gimep_bar: 3.0, exhaust_phase_deg: 0.0, map_bar: 1.1, pexh_bar: 1.2, afr: 60.0}
  D2: {gimep_bar: 6.0, exhaust_phase_deg: 0.0, map_bar: 1.5, pexh_bar: 1.6, afr: 45.0}
  D3: {gimep_bar: 3.0, exhaust_phase_deg: -34.0, map_bar: 1.1, pexh_bar: 1.2, afr: 60.0}
  D4: {gimep_bar: 6.0, exhaust_phase_deg: -34.0, map_bar: 1.5, pexh_bar: 1.6, afr: 45.0}
  D5: {gimep_bar: 3.0, exhaust_phase_deg: -49.0, map_bar: 1.1, pexh_bar: 1.2, afr: 60.0}
  D6: {gimep_bar: 3.0, exhaust_phase_deg: -64.0, map_bar: 1.1, pexh_bar: 1.2, afr: 60.0}
  D7: {gimep_bar: 3.0, exhaust_phase_deg: -64.0, map_bar: 1.1, pexh_bar: 1.6, afr: 60.0}
  D8: {gimep_bar: 3.0, exhaust_phase_deg: -64.0, map_bar: 1.1, pexh_bar: 1.9, afr: 60.0}
