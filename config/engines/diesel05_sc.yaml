# 0.5 L single-cylinder DI diesel research engine (docs/method.md sections 3 and 7).
# The source gives only: 0.5 L, single cylinder, DI diesel, valve-piston
# clearance forbids large overlap, residual via exhaust cam advance (0/34/49/64
# deg) and Pexh/Pint, 1500 rpm. Everything else is an engineering choice (EC).
name: diesel05_sc
description: 0.5 L single-cylinder DI diesel, exhaust cam advance for negative overlap
n_cylinders: 1
firing_order: [1]
fuel: diesel                   # fuel vapour species n-dodecane (see physics/gas.py), stoich. AFR 15.01
injection: di                  # fuel added over the injection window (stratified)
injection_timing:
  start_deg: -16.0             # EC: start of injection, deg after firing TDC
  duration_deg: 14.0           # EC (crank deg)
geometry:
  bore_m: 0.084                # EC (0.499 L with the stroke below)
  stroke_m: 0.090              # EC
  rod_m: 0.150                 # EC
  compression_ratio: 16.5      # EC: typical light-duty DI research engine
  pin_offset_m: 0.0            # EC
  head_area_factor: 1.0        # EC: flat fire deck
  piston_area_factor: 1.35     # EC: re-entrant bowl
valve_event_threshold_m: 1.0e-4
intake:
  n_valves: 2                  # EC
  diameter_m: 0.027            # EC
  port_diameter_m: 0.032       # EC
  default_cam: standard
  phase_min_deg: 0.0           # EC: fixed intake cam
  phase_max_deg: 0.0
  cd:                          # EC
    l_over_d:  [0.0, 0.025, 0.05, 0.075, 0.10, 0.125, 0.15, 0.20, 0.25, 0.30, 0.40]
    forward:   [0.70, 0.70, 0.70, 0.69, 0.67, 0.64, 0.61, 0.55, 0.49, 0.44, 0.36]
    reverse:   [0.65, 0.65, 0.65, 0.64, 0.62, 0.59, 0.56, 0.50, 0.45, 0.40, 0.33]
  cams:
    standard:                  # EC: small overlap (valve-piston clearance)
      duration_deg: 225.0
      max_lift_m: 8.0e-3
      centre_deg: 467.5        # IVO 355, IVC 580
      ramp_height_m: 0.25e-3
      ramp_deg: 20.0
      lash_m: 0.08e-3
exhaust:
  n_valves: 2                  # EC
  diameter_m: 0.025            # EC
  port_diameter_m: 0.030       # EC
  default_cam: standard
  phase_min_deg: -70.0         # EC: exhaust cam ADVANCE up to 70 deg (negative retard);
  phase_max_deg: 0.0           #     the source's points use 0/34/49/64 deg advance
  cd:                          # EC
    l_over_d:  [0.0, 0.025, 0.05, 0.075, 0.10, 0.125, 0.15, 0.20, 0.25, 0.30, 0.40]
    forward:   [0.70, 0.70, 0.70, 0.69, 0.67, 0.65, 0.62, 0.57, 0.52, 0.47, 0.40]
    reverse:   [0.65, 0.65, 0.65, 0.64, 0.62, 0.60, 0.57, 0.52, 0.47, 0.42, 0.36]
  cams:
    standard:
      duration_deg: 235.0      # EC
      max_lift_m: 8.0e-3       # EC
      centre_deg: 252.5        # EC: EVO 135, EVC 370 (parked)
      ramp_height_m: 0.25e-3
      ramp_deg: 20.0
      lash_m: 0.08e-3
thermal:
  t_wall_cyl_k: 423.15         # EC
  t_wall_head_k: 473.15        # EC
  t_wall_piston_k: 553.15      # EC
  t_wall_int_port_k: 353.15    # EC
  t_wall_exh_port_k: 573.15    # EC
  t_wall_int_runner_far_k: 320.0  # EC: intake runner wall at its plenum end (manifold surface
                               # ~47 C, warmer than the air it carries); the core's runner wall runs
                               # linearly from t_wall_int_port_k at the valve to it (was: the
                               # manifold air, t_int). docs/findings/intrinsic_error.md "Intake side"
imaginary_pipes:
  intake_volume_m3: 0.30e-3    # EC: port + runner to the surge tank (~260 mm x 38 mm); RGF
                               # at large exhaust advance is sensitive to it (NVO gas blows back)
  exhaust_volume_m3: 0.10e-3   # EC: port + ~120 mm of pipe, 33 mm dia
  h_min_w_m2k: 20.0            # EC
blowby:
  crankcase_pressure_pa: 1.0e5 # EC
  nominal_fraction: 0.02       # source (the paper's sensitivity table, docs/method.md §3): 2 % of the trapped mass per cycle;
                               # the estimator's nominal, its sensitivity +/-0.02 around it
input_uncertainty:             # 1-sigma input uncertainties of the published rgf_sigma, own units
  compression_ratio: 0.1       # EC: production tolerance of a known compression ratio
structural_uncertainty:        # the estimator's structural 1-sigma on this engine (published rgf_sigma)
  rgf_sigma: 0.0062            # fraction RGF: RMS intrinsic error, perfect inputs, independent truth
  source: "development set config/devsets/diesel05_sc.yaml (DD1-DD8, 8/8 converged, RMS 0.615 %), runner column capped at the port's critical flux + Woschni C1 by the period, branch s9-diesel, 2026-12-18 (before: 0.0073, branch s8-estacc); D1-D8 never set it"
thermocouple:                  # EC
  bead_diameter_m: 1.5e-3
  bead_density_kg_m3: 8700.0
  bead_cp_j_kgk: 450.0
  emissivity: 0.8
  wire_diameter_m: 0.5e-3
  wire_conductivity_w_mk: 25.0
  immersion_length_m: 0.025
polyc_window:
  start_deg: -90.0
  length_deg: 30.0
combustion_defaults:
  wiebe_m: 1.5                 # EC
  combustion_efficiency: 0.99  # EC
  t_fuel_k: 350.0              # EC: fuel vapour temperature at injection (no latent heat modelled)
