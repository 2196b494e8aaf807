# 1.6 L four-cylinder turbocharged homogeneous GDI with a 65-deg intake phaser
# (docs/method.md sections 3 and 7). The source gives: 1.6 L, 4 cylinders, turbo,
# homogeneous GDI, 65 deg intake phaser, RGF 10-40 %, 1000/1500/2500 rpm at
# 2.0/3.5/4.5 bar NMEP. Everything else is an engineering choice (EC).
name: gdi16_i4
description: 1.6 L turbo homogeneous GDI I4, 65 deg intake phaser
n_cylinders: 4
firing_order: [1, 3, 4, 2]     # EC (the usual I4 order)
fuel: gasoline                 # iso-octane vapour: stoichiometric AFR 15.12
injection: pfi                 # homogeneous early injection: fuel vapour premixed with the air
geometry:
  bore_m: 0.079                # EC (0.3995 L/cyl, 1.598 L)
  stroke_m: 0.0815             # EC
  rod_m: 0.140                 # EC
  compression_ratio: 10.5      # EC
  pin_offset_m: 0.0            # EC
  head_area_factor: 1.15       # EC
  piston_area_factor: 1.10     # EC
valve_event_threshold_m: 1.0e-4
intake:
  n_valves: 2
  diameter_m: 0.030            # EC
  port_diameter_m: 0.036       # EC
  default_cam: standard
  phase_min_deg: 0.0           # source: 65 deg intake phaser (advance from park)
  phase_max_deg: 65.0
  cd:                          # EC
    l_over_d:  [0.0, 0.025, 0.05, 0.075, 0.10, 0.125, 0.15, 0.20, 0.25, 0.30, 0.40]
    forward:   [0.70, 0.70, 0.70, 0.69, 0.67, 0.64, 0.61, 0.55, 0.49, 0.44, 0.36]
    reverse:   [0.65, 0.65, 0.65, 0.64, 0.62, 0.59, 0.56, 0.50, 0.45, 0.40, 0.33]
  cams:
    standard:
      duration_deg: 240.0      # EC
      max_lift_m: 9.0e-3       # EC
      centre_deg: 495.0        # EC: parked IVO 375 (late), IVC 615; full advance IVO 310
      ramp_height_m: 0.30e-3
      ramp_deg: 22.0
      lash_m: 0.08e-3
exhaust:
  n_valves: 2
  diameter_m: 0.026            # EC
  port_diameter_m: 0.032       # EC
  default_cam: standard
  phase_min_deg: 0.0           # fixed exhaust cam (source mentions only an intake phaser)
  phase_max_deg: 0.0
  cd:                          # EC
    l_over_d:  [0.0, 0.025, 0.05, 0.075, 0.10, 0.125, 0.15, 0.20, 0.25, 0.30, 0.40]
    forward:   [0.70, 0.70, 0.70, 0.69, 0.67, 0.65, 0.62, 0.57, 0.52, 0.47, 0.40]
    reverse:   [0.65, 0.65, 0.65, 0.64, 0.62, 0.60, 0.57, 0.52, 0.47, 0.42, 0.36]
  cams:
    standard:
      duration_deg: 250.0      # EC
      max_lift_m: 8.5e-3       # EC
      centre_deg: 255.0        # EC: EVO 130, EVC 380
      ramp_height_m: 0.30e-3
      ramp_deg: 22.0
      lash_m: 0.08e-3
thermal:
  t_wall_cyl_k: 423.15         # EC
  t_wall_head_k: 453.15        # EC
  t_wall_piston_k: 523.15      # EC
  t_wall_int_port_k: 373.15    # EC
  t_wall_exh_port_k: 673.15    # EC
  t_wall_int_runner_far_k: 320.0  # EC: intake runner wall at its plenum end (manifold surface
                               # ~47 C, warmer than the air it carries); the core's runner wall runs
                               # linearly from t_wall_int_port_k at the valve to it (was: the
                               # manifold air, t_int). docs/findings/intrinsic_error.md "Intake side"
imaginary_pipes:
  intake_volume_m3: 0.34e-3    # EC: the intake runner, plenum to valve (0.30 m, 40 -> 36 mm), the
                               # volume the core's runner model lives in (as the GM and diesel files
                               # state theirs). Was 0.12 L, "port + 100 mm of runner", a choice made
                               # for the mixed imaginary pipe; on the development set
                               # (config/devsets/gdi16_i4.yaml, 2026-12-18) the bias went +1.17 ->
                               # +0.56 % RGF (independent truth), +1.39 -> +0.75 % (shared):
                               # docs/findings/intrinsic_error.md, section "Development sets"
  exhaust_volume_m3: 0.07e-3   # EC: port + 75 mm of runner, 34 mm dia
  h_min_w_m2k: 20.0            # EC
blowby:
  crankcase_pressure_pa: 1.0e5 # EC
  nominal_fraction: 0.02       # source (the paper's sensitivity table, docs/method.md §3): 2 % of the trapped mass per cycle;
                               # the estimator's nominal, its sensitivity +/-0.02 around it
port_fuel:                     # the port-injected fuel in the estimator's fresh charge (physics/port_fuel.py)
  model: film                  # film: liquid at t_fuel_k, wall_film_fraction of it evaporated off the
                               # intake port wall (vapour at the wall temperature capped at the fuel's
                               # boiling point at MAP), the rest cooling the air; manifold_vapour: the fuel
                               # as vapour at the intake temperature (no latent heat). Measured 2026-12-18
                               # (docs/findings/intrinsic_error.md, "Port fuel in the estimator's fresh
                               # charge" and "Session 10 integration")
  wall_film_fraction: 0.5      # literature nominal, not fitted: closed-valve injection at the back of the
                               # valve deposits most of the spray on valve and port (Heywood 1988, ch. 7);
                               # x-tau wall-film models of warm port-injected engines fit deposited
                               # fractions of order 0.2-0.8 (Aquino 1981, SAE 810494): the middle. 1-sigma
                               # 0.17 (that range as a uniform distribution; estimate/uncertainty.py)
input_uncertainty:             # 1-sigma input uncertainties of the published rgf_sigma, own units
  compression_ratio: 0.1       # EC: production tolerance of a known compression ratio
structural_uncertainty:        # the estimator's structural 1-sigma on this engine (published rgf_sigma)
  rgf_sigma: 0.0046            # fraction RGF: RMS intrinsic error, perfect inputs, independent truth
  source: "development set config/devsets/gdi16_i4.yaml (G01-G10, 10/10 converged, RMS 0.46 %), the port fuel film in the test cell and in the estimator, session 10, 2026-12-18 (before: 0.0060, branch s8-estacc); the 23 test-cell points never set it"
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
  wiebe_m: 2.0                 # EC
  combustion_efficiency: 0.98  # EC
  t_fuel_k: 300.0
