# Held-out validation sets (issue 13): the TEST SET. No modelling or estimator choice may look at
# these points (the 26 SPEC cases of config/cases/gm42_l6.yaml are the fit/decision set); they are
# run and reported only:
#   rgf intrinsic --engine gm42_l6 --cases-file config/heldout/gm42_l6.yaml
#   rgf intrinsic --engine gdi16_i4          (all its test-cell points)
#   rgf intrinsic --engine diesel05_sc       (D1-D8)
# frozen_at_commit: the commit of the branch before the files below were added (the points
# were written down before any of them was simulated); the commit adding them follows it.
frozen_at_commit: ae2380e
sets:
  - engine: gm42_l6
    cases_file: config/heldout/gm42_l6.yaml
    cases: all                # h01-h24, off the Table 1 grid
  - engine: gdi16_i4
    cases_file: config/cases/gdi16_i4.yaml
    cases: all
  - engine: diesel05_sc
    cases_file: config/cases/diesel05_sc.yaml
    cases: [D1, D2, D3, D4, D5, D6, D7, D8]
