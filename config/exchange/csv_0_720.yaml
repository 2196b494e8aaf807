# Channel map for CSV exports: an angle-domain file (column CA in deg, cumulative, 0 = gas-
# exchange TDC, cycles 0..720) and a cycle-domain file (column CYCLE). Header cells are
# "NAME [unit]". `rgf import angle.csv cycle.csv --map csv_0_720 --bag OUT`.
format: rgf-channel-map
version: 1
angle_domain:
  master: CA                  # the crank-angle column
  master_unit: deg
  zero: gas_exchange_tdc      # 0 deg = gas-exchange TDC, firing TDC at 360
  cycle_start_deg: 0.0        # the file's cycles run 0..720 deg
  step_deg: 0.5
  pressure:
    unit: bar
    absolute: false
    cylinders: {1: PCYL1, 2: PCYL2, 3: PCYL3, 4: PCYL4, 5: PCYL5, 6: PCYL6}
    tdc_offset_deg: {}
cycle_domain:
  cycle: CYCLE
  channels:
    engine_speed_rpm: {name: N, unit: 1/min}
    intake_manifold_pressure_pa: {name: P_INT, unit: mbar}
    exhaust_manifold_pressure_pa: {name: P_EXH, unit: mbar}
    intake_air_temperature_k: {name: T_INT, unit: degC}
    exhaust_temperature_k: {name: T_EXH, unit: degC}
    air_mass_flow_kg_s: {name: MAF, unit: kg/h}
    fuel_mass_flow_kg_s: {name: FUEL, unit: kg/h}
    intake_cam_phase_deg: {name: VCT_IN, unit: deg}
    exhaust_cam_phase_deg: {name: VCT_EX, unit: deg}
