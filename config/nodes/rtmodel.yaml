# rgf_rtmodel: real-time RGF model (ROS parameter file).
/**/rgf_rtmodel:
  ros__parameters:
    calibration: gm42_l6_demo.json   # file, or a name in config/calibration/
    frame_id: testcell
    queue_depth: 500                 # averages subscription depth, messages: a stalled process catches up
                                     # (0.3 ms per cycle) instead of losing cycles
    diagnostics_period_s: 1.0        # /diagnostics period, s
