# `rgf doe --plan PLAN.yaml`: the graph that records a design-of-experiments session.
# The plan (config/doe/*.yaml) replaces the test cell's schedule; everything else is here.
# Engineering choices: the engine mean and two cylinders are estimated (as in the demo), so a
# window is estimated before the next arrives; every window is estimated (queued, see below)
# and recorded, the fit picks the steady, converged ones.
launch:
  nodes: [testcell, window, estimator, recorder]
  mode: single
  params_files: [testcell.yaml, window.yaml, estimator.yaml, recorder.yaml]
  duration_s: 0                   # the plan decides

rgf_testcell:
  ros__parameters:
    speedup: 1.0
    precompute_all: true          # simulate every point first (cached under out/cache/testcell)
    wait_for_subscribers: 2       # window and recorder on /rgf/pressure

rgf_estimator:
  ros__parameters:
    cylinders: [1, 4]
    # a calibration session estimates every window, however loaded the machine (on-line nodes
    # skip busy windows, which would make the fitted data depend on the load): queued, bounded
    skip_when_busy: false
    max_queued_windows: 64          # a whole session's windows (8 points x 3); beyond: counted drops
    startup_timeout_s: 900.0      # a first session on a fresh clone compiles the numba kernels (minutes under load)

rgf_window:
  ros__parameters:
    window:
      n_cycles: 10

rgf_recorder:
  ros__parameters:
    bag_name: ""                  # rgf_<date>_<time> under bags/tmp (or --out)
