# Real-time model RGF for one engine cycle (lookup tables + regression, SAE 2008-01-0093 §6).
# When in_range is false at least one input was clamped to the calibrated range (the value is
# the model at the clamped inputs, not an extrapolation), or the model's RGF is above the
# calibration's output limit (the value is the model's, published unclamped: see clamped_inputs).

std_msgs/Header header        # stamp: time of publication; frame_id: engine/test cell id
uint64 cycle                  # engine cycle number of the inputs, dimensionless
float64 rgf                   # residual gas fraction, fraction 0..1 (NaN when inputs were invalid)
float64 engine_speed_rpm      # input: engine speed, rev/min
float64 intake_cam_phase_deg  # input: intake cam advance, crank deg
float64 exhaust_cam_phase_deg # input: exhaust cam retard, crank deg
float64 intake_pressure_pa    # input: intake manifold pressure, Pa
float64 exhaust_pressure_pa   # input: exhaust manifold pressure, Pa
bool in_range                 # false when any input was outside the calibration and clamped, or rgf is above its output limit
bool valid                    # false when inputs were missing/invalid (rgf is NaN then)
string calibration_id         # identity of the calibration file used
# Which inputs were clamped, and to what (all empty / equal to the inputs when in_range is true):
string clamped_inputs                 # comma-separated input field names that were clamped ("" = none); last "rgf" when rgf is above the calibration's output limit
float64 model_engine_speed_rpm        # speed the model was evaluated at, rev/min (NaN when not valid)
float64 model_intake_cam_phase_deg    # intake cam advance the model used, crank deg (NaN when not valid)
float64 model_exhaust_cam_phase_deg   # exhaust cam retard the model used, crank deg (NaN when not valid)
float64 model_intake_pressure_pa      # intake pressure the model used, Pa (NaN when not valid)
float64 model_exhaust_pressure_pa     # exhaust pressure the model used, Pa (NaN when not valid)
builtin_interfaces/Time input_stamp  # header stamp of the CycleAverages this value was computed from (source time)
float64 input_to_publish_latency_s   # publish time minus input_stamp (source -> this publish), s; NaN when the input had no stamp
string reason                        # "" when valid; else why not (check reason, cycle_outlier, cycle_counter_reset ...)
string publisher_id           # who published this stream: node name + '/' + a random id per node start (see nodes/stream_guard.py)
uint64 sequence               # message number in this publisher's stream, dimensionless: 1, 2, 3 ... (0 = not set); a consumer rejects repeats and older numbers
