# GM 4.2 L inline six (truck), docs/method.md section 7 and section 3.
# Values marked "source" come from docs/method.md; everything marked "EC" is an
# engineering choice (the source does not give it).
name: gm42_l6
description: GM 4.2 L L6 truck engine, 4 valves/cylinder, EIVC + dual-independent cam phasing
n_cylinders: 6                 # source
firing_order: [1, 5, 3, 6, 2, 4]   # source
fuel: gasoline                 # PFI; fuel vapour species iso-octane (see physics/gas.py): its
                               # stoichiometric AFR is 15.12 (lambda = 1), so AFR 14.5 is lambda 0.96
injection: pfi                 # pfi | di
geometry:
  bore_m: 0.093                # source
  stroke_m: 0.102              # source
  rod_m: 0.160                 # EC (rod/crank ratio 3.14, typical for this class)
  compression_ratio: 10.0      # source
  pin_offset_m: 0.0            # EC
  head_area_factor: 1.15       # EC: pent-roof fire deck area / bore area
  piston_area_factor: 1.05     # EC: flat-top piston with valve reliefs
valve_event_threshold_m: 0.0     # lift (m) that defines IVO/IVC/EVO/EVC and cam durations ...
valve_event_reference: cam       # ... on the cam lift before lash, so 0 = start of the opening ramp.
# EC, calibrated (2026-12-12): the docs/method.md §3 table's events are read as GT-Power lift-array events
# (zero cam lift), and the ramps are 0.30 mm over 36 crank deg (18 cam deg, a typical quietening
# ramp). Chosen among three conventions by the simulated test cell's NMEP at the docs/method.md §3 table's MAP
# for cases 2, 6, 8, 10, 12, 14, 16, 23 (paper NMEP is an outcome of its calibrated GT-Power model
# at that MAP): RMS log-ratio of NMEP 0.19 with this choice; 0.30 with 24-deg ramps; 0.25 with
# 48-deg ramps; about 0.6 with the earlier 0.1 mm valve-lift threshold and 24-deg ramps, which
# re-breathed so much exhaust at the large-overlap EIVC cases that case 8 ran at RGF 0.79 and
# NMEP 0.9 bar (paper 3.5 bar; paper RGF range 4-44 %). Case 12 (4000 rpm) stays 55 % above the
# paper's NMEP with every choice (docs/findings/cam_convention.md).
intake:
  n_valves: 2                  # source (4 valves per cylinder)
  diameter_m: 0.033            # EC: inner seat diameter (reference for L/D and curtain area);
                               # 0.355 bore (was 0.035), see the Cd note below
  port_diameter_m: 0.047       # docs/method.md §4 port-pressure method: intake pipe diameter 47 mm
  default_cam: eivc
  phase_min_deg: -70.0         # EC: intake advance authority, crank deg (negative = retard
  phase_max_deg: 90.0          #     beyond park, needed only by the NVO cases 23 and 26)
  cd:                          # EC: Cd on the curtain area pi*D*L, forward = port -> cylinder.
    # Above L/D 0.1 the open-port table (0.55 at L/D 0.2) is scaled down linearly to x0.6 at
    # L/D >= 0.2: a masked (shrouded) intake valve, as low-lift EIVC heads use for charge
    # motion, flows like an open port at low lift and loses the high-lift gain (seat-based
    # flow coefficient 0.26 at L/D 0.2). Decided (2026-12-17) with the 33 mm seat, the 36 mm
    # runner and the exhaust restriction on the test cell's NMEP at the paper's MAP (cases 8-13:
    # 4000 rpm +55 % -> +8 %), docs/findings/testcell_breathing.md.
    l_over_d:  [0.0, 0.025, 0.05, 0.075, 0.10, 0.125, 0.15, 0.20, 0.25, 0.30, 0.40]
    forward:   [0.70, 0.70, 0.70, 0.69, 0.67, 0.576, 0.488, 0.330, 0.294, 0.264, 0.216]
    reverse:   [0.65, 0.65, 0.65, 0.64, 0.62, 0.531, 0.448, 0.300, 0.270, 0.240, 0.198]
  cams:
    eivc:                      # source: 7.0 mm lift, 210 crank deg (read as threshold duration)
      duration_deg: 210.0
      max_lift_m: 7.0e-3
      centre_deg: 465.0        # EC: parked IVO = 360 (phase 0), mapping grid IVO 280-360 = 0-80 advance
      ramp_height_m: 0.30e-3   # EC
      ramp_deg: 36.0           # EC (crank deg), see valve_event_reference
      lash_m: 0.08e-3          # source: nominal effective lash 0.08 mm
    nvo:                       # EC (2026-12-18): the NVO cases' own low-lift intake lobe, 190 crank deg,
      duration_deg: 190.0      # 5.0 mm (a real NVO / low-lift lobe is shorter and lower than the
      max_lift_m: 5.0e-3       # EIVC one). With the EIVC lobe the cell trapped 15 % more air per bar
      centre_deg: 465.0        # of MAP at case 25 (valve seated near BDC) than at 23 (late closing);
      ramp_height_m: 0.30e-3   # the paper's NMEP implies the same air at all four NVO cases. NMEP at
      ramp_deg: 42.0           # the paper's MAP, cases 23-26: 1.11/1.04/1.26/1.07 -> 1.08/0.97/1.06/1.09
      lash_m: 0.08e-3          # of the paper (docs/findings/testcell_breathing.md, second pass)
    conventional:              # EC: production-like cam for cases 14-15 and beyond
      duration_deg: 250.0
      max_lift_m: 10.0e-3
      centre_deg: 485.0        # parked IVO 360, IVC 610
      ramp_height_m: 0.30e-3
      ramp_deg: 36.0
      lash_m: 0.08e-3
exhaust:
  n_valves: 2                  # source
  diameter_m: 0.030            # EC
  port_diameter_m: 0.040       # docs/method.md §4: exhaust pipe diameter 40 mm
  default_cam: standard
  phase_min_deg: -40.0         # EC: exhaust retard authority; -40..0 (advance) is needed by
  phase_max_deg: 100.0         #     the NVO cases, 75..100 by the DECP cases 19-22
  cd:                          # EC: forward = cylinder -> port
    l_over_d:  [0.0, 0.025, 0.05, 0.075, 0.10, 0.125, 0.15, 0.20, 0.25, 0.30, 0.40]
    forward:   [0.70, 0.70, 0.70, 0.69, 0.67, 0.65, 0.62, 0.57, 0.52, 0.47, 0.40]
    reverse:   [0.65, 0.65, 0.65, 0.64, 0.62, 0.60, 0.57, 0.52, 0.47, 0.42, 0.36]
  cams:
    standard:
      duration_deg: 292.0      # EC: makes the docs/method.md §6 mapping grid (EVO 90-165) cover the EVC
                               #     of the EIVC cases 1-13 (386-456): 90+292=382, 165+292=457
      max_lift_m: 10.0e-3      # EC
      centre_deg: 236.0        # EC: parked EVO 90, EVC 382
      ramp_height_m: 0.30e-3
      ramp_deg: 36.0
      lash_m: 0.08e-3
thermal:                       # defaults of the SimInputs thermal fields
  t_wall_cyl_k: 423.15         # source: cylinder wall 150 C nominal
  t_wall_head_k: 453.15        # EC
  t_wall_piston_k: 523.15      # EC
  t_wall_int_port_k: 393.15    # source: intake port surface 120 C nominal
  t_wall_exh_port_k: 673.15    # EC
  t_wall_int_runner_far_k: 320.0  # EC: intake runner wall at its plenum end (manifold surface
                               # ~47 C, warmer than the air it carries); the core's runner wall runs
                               # linearly from t_wall_int_port_k at the valve to it (was: the
                               # manifold air, t_int). docs/findings/intrinsic_error.md "Intake side"
imaginary_pipes:
  intake_volume_m3: 0.491e-3   # the engine's intake runner, plenum to valve: 0.42 m long, 41.1 -> 36 mm
                               # (a cone, 0.491 L; 0.67 L before 2026-12-18, the runner of 48 -> 42 mm the
                               # engine had before the breathing change, docs/findings/testcell_breathing.md).
                               # The cylinder-pressure method's boundary is where MAP and T_int are measured,
                               # the manifold, so the pipe between it and the valve is the runner; its wall
                               # heats the fresh charge. (The port-pressure method uses its own
                               # transducer-to-valve pipes, docs/method.md §4: estimate.EstimatorConfig.port_pipe_length_*.)
  intake_diameter_m: 0.0386    # the runner's volume-mean diameter: with the volume, its 0.42 m length (the
                               # column's inertia) and its wall area 4 V / D (before: the 47 mm port diameter).
                               # The engine's geometry, not the test cell's sub-models. Adopted 2026-12-18 on
                               # GM 26 (docs/findings/intrinsic_error.md, "Intake runner geometry").
  exhaust_volume_m3: 0.094e-3  # docs/method.md §4 transducer-to-valve pipe: 75 mm x 40 mm dia
  h_min_w_m2k: 20.0            # EC: floor of the pipe HT coefficient when the flow stops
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
  rgf_sigma: 0.0038            # fraction RGF: RMS intrinsic error, perfect inputs, independent truth
  source: "decision set config/cases/gm42_l6.yaml (26/26 converged, RMS 0.38 %), the port fuel film in the test cell and in the estimator + fallbacks after a suspect fit, session 10, 2026-12-18 (before: 0.0054, RMS 0.54 % without the film, session 9); h01-h24 never set it"
thermocouple:                  # exhaust thermocouple (EC: 1.5 mm exposed junction type K)
  bead_diameter_m: 1.5e-3
  bead_density_kg_m3: 8700.0
  bead_cp_j_kgk: 450.0
  emissivity: 0.8
  wire_diameter_m: 0.5e-3
  wire_conductivity_w_mk: 25.0
  immersion_length_m: 0.025
polyc_window:
  start_deg: -90.0             # source: 30 deg starting 90 deg BTDC
  length_deg: 30.0
combustion_defaults:
  wiebe_m: 2.0                 # EC
  combustion_efficiency: 0.98  # EC
  t_fuel_k: 300.0              # fuel temperature at the injector (port fuel: liquid, section port_fuel)
