# rgf_testcell: the simulated test cell as a publisher (ROS parameter file).
# The schedule is parallel arrays, one entry per step (NaN = the case's own value).
/**/rgf_testcell:
  ros__parameters:
    engine: gm42_l6               # config/engines, config/testcell, config/cases
    records: [""]                 # saved TestCellRecord .npz files to stream instead of simulating
    schedule:
      case: ["8"]                 # docs/method.md section 3 case names
      intake_phase_deg: [.nan]    # intake cam advance per step, crank deg
      exhaust_phase_deg: [.nan]   # exhaust cam retard per step, crank deg
      map_pa: [.nan]              # intake manifold pressure per step (load steps), Pa
      duration_s: [30.0]          # engine time per step, s
    loop_schedule: false
    precompute_all: false         # true: simulate every point before streaming
    n_record_cycles: 20           # distinct simulated cycles per point (streamed round-robin), dimensionless
    step_deg: 0.5                 # crank-angle resolution of the traces, deg
    speedup: 1.0                  # 1 = real engine timing; 0 = as fast as possible
    wait_for_subscribers: 1       # subscribers on /rgf/pressure before streaming
    wait_for_averages_subscribers: 0   # ... on /rgf/averages (0 = the same number)
    wait_timeout_s: 10.0          # s
    cache_dir: ""                 # "" = out/cache/testcell (gitignored)
    sensors: ""                   # SensorConfig keyword arguments as YAML ("" = the test cell's defaults)
    first_cycle: 1
    exit_when_done: true
    frame_id: testcell
    diagnostics_period_s: 1.0     # s
