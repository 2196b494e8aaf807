# Result of the on-line residual estimator for one window of cycles and one cylinder
# (cylinder 0 = engine mean). A window that failed has converged = false, status
# explaining why, and NaN in rgf: never use rgf unless converged is true.

uint8 METHOD_CYLINDER_PRESSURE = 0   # SAE 2008-01-0093 cylinder-pressure method
uint8 METHOD_PORT_PRESSURE = 1       # three-pressure (port-pressure) method

std_msgs/Header header        # stamp: time the estimate was produced; frame_id: engine/test cell id
uint64 first_cycle            # first engine cycle of the window, dimensionless
uint64 last_cycle             # last engine cycle of the window (inclusive), dimensionless
uint8 cylinder                # cylinder number 1..N, 0 = engine mean
uint8 method                  # one of METHOD_*
float64 rgf                   # residual gas fraction: burned gas at IVC (less EGR) / M_trap, as CO2 sampling counts it, fraction 0..1
float64 rgf_sigma             # 1-sigma uncertainty of rgf, fraction: the inputs' part and the method's structural part in quadrature
float64 rgf_no_fuel           # RGF with M_trap = M_air + M_resid (late-injection definition), fraction
float64 rgf_burned            # equal to rgf (kept for readers of the older field), fraction
float64 burned_gas_fraction   # total burned gas at IVC (residual + EGR) / M_trap, fraction
float64 trapped_air_kg        # trapped fresh air at IVC, kg
float64 trapped_fuel_kg       # trapped fuel at IVC, kg
float64 trapped_residual_kg   # trapped residual (internal burned gas) at IVC, kg
float64 temperature_ivc_k     # in-cylinder gas temperature at IVC, K
float64 fitted_intake_pressure_pa   # constant intake boundary pressure fitted to airflow, Pa
float64 fitted_exhaust_pressure_pa  # constant exhaust boundary pressure after fitting, Pa
float64 exhaust_ht_multiplier       # fitted exhaust-pipe heat-transfer multiplier, dimensionless
float64 pegging_offset_pa           # offset added to the relative pressure trace, Pa
float64 polyc_measured              # compression polytropic exponent of the pegged measured trace, dimensionless
float64 polyc_simulated             # compression polytropic exponent of the simulation, dimensionless
float64 airflow_mismatch            # (simulated - measured) / measured air flow, fraction
float64 pressure_mismatch_pa        # simulated - measured mean pressure in the compression window, Pa
float64 exhaust_temperature_mismatch_k  # simulated - measured exhaust thermocouple reading, K
uint32 iterations                   # optimizer iterations used, dimensionless
bool converged                      # true when every target is met within tolerance
string status                       # "ok" or the reason the window failed / is doubtful
builtin_interfaces/Time input_stamp       # source stamp of the newest input of the window (its last cycle's averages)
float64 input_age_s                       # publish time minus input_stamp, s (NaN without a source stamp)
float64 pressure_residual_rms_pa          # RMS of simulated - measured (pegged) pressure over the compression target window, Pa
float64 trace_residual_rms_pa             # RMS of simulated - measured pressure from IVC to TDC, Pa (shape of the whole compression)
float64 polyc_expansion_measured          # expansion polytropic exponent of the pegged measured trace, dimensionless
float64 polyc_expansion_simulated         # expansion polytropic exponent of the simulation, dimensionless
float64 noise_rms_pa                      # high-pass RMS of the measured ensemble trace (sensor noise estimate), Pa
bool suspect                              # true when a plausibility check failed (then converged = false and status says why)
