# rgf_estimator: on-line residual estimator (ROS parameter file).
/**/rgf_estimator:
  ros__parameters:
    engine: gm42_l6               # config/engines/<engine>.yaml
    n_cylinders: 6                # cylinders of the engine (air/fuel flow split per cylinder)
    cylinders: [0]                # cylinders to estimate, [0] = all; cylinder 0 (engine mean) is always published
    intake_cam: ""                # cam lobes fitted (names in the engine file), "" = the engine default
    exhaust_cam: ""
    worker: process               # estimation in a worker process ("process") or thread ("thread")
    skip_when_busy: true          # on-line: only the newest waiting window is kept (older ones published as skipped)
    startup_timeout_s: 180.0      # worker start incl. numba compilation, s
    frame_id: testcell
    diagnostics_period_s: 1.0     # /diagnostics period, s
    estimator:                    # EstimatorConfig fields (estimate/estimator.py)
      resid_mode: bc              # residual modulation: a | b | c | bc (paper's most robust: bc)
      pegging: polyc              # polyc (auto-pegging) | bdc_map | exhaust_window | known
      intake_temperature_site: manifold  # where the intake air thermocouple sits: manifold | air-box (before the plenum)
      fallback_choice: pre-ivc-pressure  # when the set-up fails: the fallback closest to the measured pre-IVC pressure | first
      compute_sigma: true         # 1-sigma RGF from input uncertainties (Jacobian)
