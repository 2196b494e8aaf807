# `make demo` / `rgf demo`: the whole graph on the simulated GM 4.2 L six at case 8
# (1400 rpm, MAP 0.90 bar, EIVC, docs/method.md section 3) while the intake cam phaser moves
# 52 -> 42 -> 32 deg advance (less overlap -> less residual), 10 s each, about 30 s.
# Engineering choices: case 8's own 52 deg first, then two steps of less overlap; cylinders
# 1 and 4 (and their mean) are estimated, so that a window (0.86 s) is estimated long before
# the next one arrives on this 2-core machine (warm start about 0.02 s per cylinder).
launch:
  nodes: [testcell, window, estimator, rtmodel, recorder, liveview]   # liveview: off with --no-liveview
  mode: single
  params_files: [testcell.yaml, window.yaml, estimator.yaml, rtmodel.yaml, recorder.yaml, liveview.yaml]
  duration_s: 0                   # the schedule decides (3 x 10 s)

/**/rgf_testcell:
  ros__parameters:
    schedule:
      case: ["8", "8", "8"]
      intake_phase_deg: [52.0, 42.0, 32.0]   # crank deg advance (case 8's own: 52)
      exhaust_phase_deg: [.nan]
      map_pa: [.nan]
      duration_s: [10.0, 10.0, 10.0]         # s per step
    speedup: 1.0
    precompute_all: true          # simulate every point first (cached under out/cache/testcell)
    wait_for_subscribers: 2       # window and recorder on /rgf/pressure ...
    wait_for_averages_subscribers: 3   # ... and the rtmodel too on /rgf/averages

/**/rgf_estimator:
  ros__parameters:
    cylinders: [1, 4]

/**/rgf_window:
  ros__parameters:
    window:
      n_cycles: 10                # 10 cycles = 0.86 s at 1400 rpm

/**/rgf_recorder:
  ros__parameters:
    bag_name: ""                  # rgf_<date>_<time> under bags/tmp
    retention_max_bags: 10        # bags/tmp (or --out) keeps the 10 newest demo bags, oldest deleted at start
    retention_max_bytes: 1000000000   # ... and at most 1 GB of bags there, bytes
