# rgf_window: checks, alignment and windows (ROS parameter file).
/**/rgf_window:
  ros__parameters:
    frame_id: testcell            # engine / test cell id put in published headers
    diagnostics_period_s: 1.0     # /diagnostics period, s
    log_throttle_s: 2.0           # at most one warning per reason class per this many s
    ingest:
      n_cylinders: 6              # cylinders numbered 1..n, dimensionless
      theta_step_deg: 0.5         # expected crank step of the traces, deg
      theta_start_deg: -360.0     # expected first angle, deg after firing TDC
      cycle_length_deg: 720.0     # four-stroke cycle, deg
      p_max_pa: 3.0e+7            # highest plausible cylinder pressure, Pa
      p_span_min_pa: 1.0e+5       # smaller max-min swing = unit slip (bar/kPa), Pa
      p_abs_min_pa: 1000.0        # lowest plausible absolute pressure of a pegged trace, Pa
    window:
      n_cycles: 10                # cycles per window (1 = cycle-resolved), dimensionless
      hop_cycles: 0               # cycles between window starts, 0 = n_cycles (no overlap)
      max_pending_cycles: 8       # newer cycles seen before an incomplete cycle is dropped (covers
                                  # transport jitter between the two topics: 8 cycles = 0.32 s at 3000 rpm)
      max_lead_cycles: 128        # one stream may run this far ahead (replay bursts) before the other is taken for dead
      speed_tol_rpm: 30.0         # max-min speed allowed inside a window, rev/min
      cam_tol_deg: 1.0            # max-min cam phase allowed inside a window, crank deg
      map_tol_fraction: 0.05      # (max-min)/mean MAP allowed inside a window, fraction
