# Simulated test cell for the GM 4.2 L L6 (issue 4). Engine geometry, valves, cams
# and Cd tables come from config/engines/gm42_l6.yaml; this file holds the
# manifolds, pipes, throttle, controllers and sensor defaults. The source gives
# none of these: every value here is an engineering choice (EC) for a truck
# L6 with a single plenum and a split (2 x 3-into-1) exhaust manifold, unless marked.
# Plausibility (audit 2026-12, against the GM Atlas LL8 4.2 L I6 class): intake runners
# 350-450 mm / plenum several litres, exhaust primaries 250-450 mm at 35-40 mm bore,
# 0.5-1.5 L collector per bank; the values below sit inside those ranges, so they were
# kept. The large-overlap EIVC cases once ran at RGF 0.5-0.98 (case 8: 0.79, NMEP 0.9 bar); that
# came from the valve-event convention of the engine file, not from these manifolds, and was
# settled there (docs/findings/cam_convention.md: case 8 now RGF 0.30, NMEP 3.58 bar).
engine: gm42_l6
ambient:
  p_pa: 100000.0              # EC: test-cell ambient (docs/method.md §3 sensitivity nominal P_exh 100 kPa)
  t_k: 298.15                 # source: intake air 25 C nominal
grid:
  dx_m: 0.025                 # EC: default pipe cell size (grid study: test_grid_convergence)
  cfl: 0.8                    # CFL number of the explicit pipe scheme
  dphi_max_deg: 0.5           # largest crank step (deg) regardless of CFL
intake:
  inlet_duct:                 # airbox outlet -> throttle
    length_m: 0.60
    d_in_m: 0.080
    d_out_m: 0.075
    t_wall_k: 298.15
  throttle:
    bore_m: 0.075             # EC: 75 mm throttle body
    cd: 0.85                  # EC: effective area = cd * open fraction * bore area
  plenum:
    volume_m3: 3.0e-3         # EC: 3.0 L plenum (0.7 x displacement)
    t_wall_k: 320.0
    h_a_w_k: 2.0              # EC: wall conductance, W/K
  runner:                     # plenum -> intake valves, one per cylinder
    length_m: 0.42            # EC (tuned-length class of a truck L6)
    d_in_m: 0.0411            # plenum end (bell-mouth not modelled); EC 2026-12-17: 41 -> 36 mm
    d_out_m: 0.036            # port end (was 48 -> 42 mm; docs/findings/testcell_breathing.md)
    t_wall_in_k: 320.0        # EC: runner wall at the plenum
    t_wall_out_k: 393.15      # source: intake port surface 120 C nominal
    ht_mult: 1.0
    friction_mult: 1.0
  transducer_from_valve_m: 0.105   # source (docs/method.md section 4): intake port transducer 105 mm from valve
  injector_from_valve_m: 0.05      # EC: PFI spray target cell
exhaust:
  runner:                     # exhaust valves -> collector
    length_m: 0.45
    d_in_m: 0.036             # port end = engine port_diameter_m
    d_out_m: 0.040
    t_wall_in_k: 673.15       # engine t_wall_exh_port_k
    t_wall_out_k: 600.0
    ht_mult: 1.0
    friction_mult: 1.0
  transducer_from_valve_m: 0.075   # source (docs/method.md section 4): exhaust port transducer 75 mm from valve
  thermocouple_from_valve_m: 0.10  # EC: exhaust thermocouple in each runner
  groups: [[1, 2, 3], [4, 5, 6]]   # EC: split manifold, front and rear 3-into-1 (240 deg pulse spacing)
  collector:                  # one per group
    volume_m3: 0.8e-3         # EC
    t_wall_k: 650.0
    h_a_w_k: 5.0              # EC: wall conductance, W/K
  downpipe:                   # collector -> merge, one per group
    length_m: 0.5
    d_in_m: 0.050
    d_out_m: 0.050
    t_wall_k: 580.0
  merge:                      # Y junction ahead of the tailpipe
    volume_m3: 0.4e-3
    t_wall_k: 560.0
    h_a_w_k: 2.0
  tailpipe:                   # collector -> back-pressure restriction (cat + muffler)
    length_m: 1.5
    d_in_m: 0.060
    d_out_m: 0.060
    t_wall_k: 500.0
  restriction_area_m2: 0.8e-3 # EC: effective area of cat + muffler to ambient (was 1.2e-3:
                              # 2026-12-17, a production cat + muffler, back pressure ~ flow^2,
                              # docs/findings/testcell_breathing.md)
fuel_injection:
  pfi_start_deg: 60.0         # EC: closed-valve injection, deg after firing TDC
  pfi_duration_deg: 120.0
  # the port fuel's energy (FuelInjection): liquid at the engine file's t_fuel_k; this share of
  # the injected mass wets the port wall / back of the valve and evaporates with heat from the
  # wall (vapour at the film's temperature: the wall's, capped at the fuel's boiling point at the
  # port pressure), the rest evaporates in the gas. EC: closed-valve injection aimed at the back
  # of the valve deposits most of the spray on the valve and port (Heywood 1988, ch. 7); the
  # x-tau wall-film models of warm port-injected engines fit deposited fractions X of order
  # 0.2-0.8 (Aquino 1981, SAE 810494): 0.5, the middle of that range, not fitted here.
  # port_fuel_model: cell_temperature gives the cell of sessions <= 9 back (vapour at the
  # injector cell's gas temperature, no heat booked).
  port_fuel_model: film
  wall_film_fraction: 0.5
combustion:                   # test-cell burn defaults (a case may override)
  ca50_deg: 9.0               # source: nominal CA50 9 deg
  burn_10_90_deg: 30.0        # source: nominal 10-90 duration 30 deg
  ccv_sigma_ca50_deg: 0.0     # cycle-to-cycle variation (1 sigma), off by default
  ccv_sigma_duration_deg: 0.0
  blowby_fraction: 0.02       # source: 2 % nominal blowby (of trapped mass per cycle)
  afr: 14.5                   # source: nominal AFR 14.5
  burn_dilution: none         # EC: "metghalchi_keck" = burn duration by the trapped charge's dilution,
                              # partial burn / misfire at EVO (docs/findings/testcell_combustion_dilution.md)
  dilution_reference_xb: 0.2  # EC: burned-gas fraction at which burn_10_90_deg holds (with metghalchi_keck)
controllers:
  map_tol_pa: 500.0           # issue: MAP within 0.5 kPa
  nmep_tol_rel: 0.01          # issue: NMEP within 1 %
  pexh_tol_pa: 500.0
  relax: 0.7                  # EC: under-relaxation of the cycle-to-cycle updates
  map_ramp_cycles: 4.0        # EC: throttled targets are approached from 0.95 ambient with this time constant
convergence:
  max_cycles: 60
  min_cycles: 6
  rgf_tol: 2.0e-4             # change of RGF (fraction) between successive cycles
  mass_tol_rel: 1.0e-3        # relative change of trapped mass / airflow between cycles
  balance_tol_rel: 5.0e-4     # |mass in - mass out| / mass in over the cycle (storage settled)

# The truth's own cylinder sub-models (issue 13). "shared" = the estimator's own sub-models
# (Woschni, its wall temperatures, fixed-fraction blowby, the engine file's Cd, intake air
# temperature at the air box): the intrinsic error against it is a lower bound. "independent"
# = what a real engine does differently from the analyst's engine file (every value an EC,
# each within what an analyst could plausibly have got wrong): the default of every
# published accuracy figure (rgf intrinsic --truth independent). This file's default keeps
# the shared truth so the code-vs-code tests compare like with like.
truth: shared
independent_truth:
  heat_transfer: hohenberg    # Hohenberg (1979) instead of the estimator's Woschni (1967)
  ht_multiplier: 1.0
  t_wall_liner_k: 438.0        # EC: wall temperatures of the running engine, 12-20 K above the
  t_wall_head_k: 468.0         #     engine file's nominal ones (thermal survey class)
  t_wall_piston_k: 540.0
  crevice_fraction_of_clearance: 0.02   # EC: ring-land + gasket crevice, 1-3 % of clearance
                                        # volume (Namazian and Heywood 1982)
  blowby_area_m2: 1.5e-7        # EC: effective ring-pack leak area (0.1-0.3 mm^2 class)
  flow_bench_cd:              # EC: the engine's own flow-bench Cd / the engine file's table
    l_over_d:      [0.0, 0.1, 0.2, 0.3]
    intake_factor: [1.03, 1.00, 0.97, 0.96]
    exhaust_factor: [0.97, 0.99, 1.02, 1.03]
