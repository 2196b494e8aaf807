# Held-out validation sets (issue 13): the TEST SET. No modelling or estimator choice may look at
# these points (the 26 paper cases of config/cases/gm42_l6.yaml are the fit/decision set); they are
# run and reported only:
#   rgf intrinsic --engine gm42_l6 --cases-file config/heldout/gm42_l6.yaml
#   rgf intrinsic --engine gdi16_i4          (all its test-cell points)
#   rgf intrinsic --engine diesel05_sc       (D1-D8)
# frozen_at_commit: the branch commit that added the GM points (written down before any of
# them was simulated; a later rebase may change the hash: `git log --diff-filter=A --
# config/heldout/gm42_l6.yaml` finds it); sha256_16 pins the file's content.
frozen_at_commit: 441e07f      # on branch i13 (after rebasing onto main bb0e557)
sha256_16: 4140ce4bd8eb5a0e    # of config/heldout/gm42_l6.yaml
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
