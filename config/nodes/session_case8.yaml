# Records bags/case8_steady: docs/method.md section 3 case 8 (GM 4.2 L6, 1400 rpm, MAP 0.90 bar,
# EIVC, IVO 308 / EVC 443) held steady for 40 cycles. Run from the checkout:
#   rgf launch config/nodes/session_case8.yaml && mv bags/tmp/case8_steady bags/
launch:
  nodes: [testcell, window, estimator, rtmodel, recorder]
  mode: single
  params_files: [testcell.yaml, window.yaml, estimator.yaml, rtmodel.yaml, recorder.yaml]

/**/rgf_testcell:
  ros__parameters:
    schedule:
      case: ["8"]
      intake_phase_deg: [.nan]
      exhaust_phase_deg: [.nan]
      map_pa: [.nan]
      duration_s: [3.4286]        # 40 cycles at 1400 rpm, s
    n_record_cycles: 40           # every streamed cycle distinct
    speedup: 1.0
    precompute_all: true          # simulate every point first (cached under out/cache/testcell)
    wait_for_subscribers: 2       # window and recorder on /rgf/pressure ...
    wait_for_averages_subscribers: 3   # ... and the rtmodel too on /rgf/averages
/**/rgf_estimator:
  ros__parameters:
    cylinders: [1, 4]             # two cylinders (and their mean) keep the replay test short
    skip_when_busy: false         # estimate every window (the replay test compares them all)
/**/rgf_recorder:
  ros__parameters:
    bag_name: case8_steady
    zstd: true                    # keeps the bag under 5 MB
