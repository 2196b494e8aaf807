# Channel map for an MDF4 export laid out like a combustion analyzer's (KiBox-style names):
# angle domain "AD/..." on a crank-angle master (MDF4 sync type angle, radians, cumulative
# over the measurement, 0 = firing TDC of each cylinder, cycles -360..360 deg), cycle domain
# "CD/..." on a cycle-number master. Units as such exports usually carry them; the import
# converts to SI and refuses a channel whose unit in the file differs from the one stated here.
# Used by `rgf import FILE.mf4 --map kibox_like` and by rgf_player (bag: FILE.mf4).
format: rgf-channel-map
version: 1
angle_domain:
  master: ""                  # "" = the group's master channel
  master_unit: rad            # an MDF4 angle master counts radians
  zero: firing_tdc            # angle 0 = firing TDC (of the cylinder: tdc_offset_deg below = 0)
  cycle_start_deg: -360.0     # the file's cycles run -360..360 deg
  step_deg: 0.5               # crank-angle step, deg
  pressure:
    unit: bar
    absolute: false           # piezo: relative pressure, pegged by the estimator
    cylinders: {1: AD/PCYL_1, 2: AD/PCYL_2, 3: AD/PCYL_3, 4: AD/PCYL_4, 5: AD/PCYL_5, 6: AD/PCYL_6}
    tdc_offset_deg: {}        # each trace on its own cylinder's crank angle
cycle_domain:
  cycle: ""                   # "" = the group's master is the cycle number
  channels:
    engine_speed_rpm: {name: CD/SPEED, unit: rpm}
    intake_manifold_pressure_pa: {name: CD/MAP, unit: kPa}
    exhaust_manifold_pressure_pa: {name: CD/PEXH, unit: kPa}
    intake_air_temperature_k: {name: CD/T_INT, unit: degC}
    exhaust_temperature_k: {name: CD/T_EXH, unit: degC}
    air_mass_flow_kg_s: {name: CD/AIRFLOW, unit: kg/h}
    fuel_mass_flow_kg_s: {name: CD/FUELFLOW, unit: kg/h}
    egr_fraction: {name: CD/EGR, unit: "%"}
    intake_cam_phase_deg: {name: CD/CAM_INT, unit: deg}
    exhaust_cam_phase_deg: {name: CD/CAM_EXH, unit: deg}
    nmep_pa: {name: CD/NMEP, unit: bar}
