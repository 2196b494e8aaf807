# Records bags/intake_sweep: case 8 with the intake cam phaser stepped from 52 (the case's
# own) to 42 and 32 deg advance, 15 + 20 + 20 cycles; the steps fall inside windows 11..20
# and 31..40, which the window node rejects (operating_point_change). Run from the checkout:
#   rgf launch config/nodes/session_intake_sweep.yaml && mv bags/tmp/intake_sweep bags/
launch:
  nodes: [testcell, window, estimator, rtmodel, recorder]
  mode: single
  params_files: [testcell.yaml, window.yaml, estimator.yaml, rtmodel.yaml, recorder.yaml]

/**/rgf_testcell:
  ros__parameters:
    schedule:
      case: ["8", "8", "8"]
      intake_phase_deg: [52.0, 42.0, 32.0]   # crank deg advance
      exhaust_phase_deg: [.nan]
      map_pa: [.nan]
      duration_s: [1.2857, 1.7143, 1.7143]   # 15, 20, 20 cycles at 1400 rpm, s
    n_record_cycles: 20
    speedup: 1.0
    precompute_all: true          # simulate every point first (cached under out/cache/testcell)
    wait_for_subscribers: 2       # window and recorder on /rgf/pressure ...
    wait_for_averages_subscribers: 3   # ... and the rtmodel too on /rgf/averages
/**/rgf_estimator:
  ros__parameters:
    cylinders: [1, 4]
    skip_when_busy: false
/**/rgf_recorder:
  ros__parameters:
    bag_name: intake_sweep
    zstd: true
