# rgf_liveview: Foxglove-compatible live view (ROS parameter file).
rgf_liveview:
  ros__parameters:
    host: 127.0.0.1               # listen address (loopback; the cell network only if you mean it)
    port: 8765                    # TCP port, 0 = any free port (the address is printed)
    port_fallback: true           # port taken (another graph serves it): take any free port instead
    pressure_max_rate_hz: 5.0     # pressure traces forwarded per cylinder at most this often, Hz
    diagnostics_period_s: 1.0     # /diagnostics period, s
