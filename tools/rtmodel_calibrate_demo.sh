#!/usr/bin/env bash
# Re-fit (and, if asked, extend) the shipped real-time calibration config/calibration/gm42_l6_demo.json
# from the shipped test-cell maps in config/calibration/maps/ (docs/rtmodel.md, "Shipped calibration").
#
#   tools/rtmodel_calibrate_demo.sh                 # re-fit from the shipped maps (no simulation)
#   MAP=1 N_FIT=400 tools/rtmodel_calibrate_demo.sh # first map more fit points (resumable), then re-fit
#   OUT=/tmp/cal.json tools/rtmodel_calibrate_demo.sh   # write elsewhere
#
# Sets (random points of the running-domain box config/calibration/grids/gm42_l6_domain.yaml, each
# with its own seed; a rerun skips every point already in a file):
#   fit          gm42_l6_tc_fit*.jsonl: random in the box (seeds 1303, 1305, 1306, 1307, 1308, 1310), the
#                demo-region box (seed 1404), the dense large-overlap design (seed 1502,
#                grids/gm42_l6_high_overlap.yaml) and the low-speed high-MAP design (seed 1804,
#                grids/gm42_l6_low_speed_high_map.yaml, session 9c)
#   validation   gm42_l6_tc_validation_b.jsonl (seed 1501): every choice (term set, ridge, cutoff, speed
#                bandwidth of the local fit, correction table, domain rule, output limit: none or the
#                cutoff; MAP floor everywhere or only where the model reads above 0.3; the pointwise floor tau);
#                gm42_l6_tc_validation.jsonl
#                (seed 1202, the earlier validation set): a second validation figure, reported;
#                gm42_l6_tc_validation_c.jsonl (seed 1805, grids/gm42_l6_low_speed_high_map.yaml, session 9c):
#                a third figure for the decision (not given to the fit)
#   test         gm42_l6_tc_test.jsonl (seed 1101), gm42_l6_tc_test_b.jsonl (seed 1109): only reported;
#                gm42_l6_tc_test_g.jsonl (seed 1901, session 10, drawn on the film cell while its maps were
#                re-made, read once after the re-fit): reported with `rgf rtmodel report --heldout`
#   every file here was re-made in session 10 on the test cell with the port fuel film (same grids, seeds
#   and point counts); the old cell's maps, its later test files (seeds 1111, 1601, 1701, 1801) and the
#   unfitted late-exhaust map are kept in config/calibration/maps_oldcell/ (not read by this script)
# The form is `flow`: flow_log and flow_ratio lost on validation in every comparison (docs/rtmodel.md).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
R="$PY -m residual_estimator_ros.cli rtmodel"
M=config/calibration/maps
G=config/calibration/grids/gm42_l6_domain.yaml
D=config/calibration/grids/gm42_l6_demo_region.yaml
H=config/calibration/grids/gm42_l6_high_overlap.yaml
L=config/calibration/grids/gm42_l6_late_exhaust.yaml
S=config/calibration/grids/gm42_l6_low_speed_high_map.yaml
OUT=${OUT:-config/calibration/gm42_l6_demo.json}
if [ "${MAP:-0}" = 1 ]; then
  W="--source testcell --backend ${BACKEND:-process} --workers ${WORKERS:-1}"
  $R map --grid $G $W --heldout "${N_VAL_B:-250}" --seed 1501 --out $M/gm42_l6_tc_validation_b.jsonl
  $R map --grid $G $W --heldout "${N_VAL:-120}" --seed 1202 --out $M/gm42_l6_tc_validation.jsonl
  $R map --grid $S $W --heldout "${N_VAL_C:-70}" --seed 1805 --out $M/gm42_l6_tc_validation_c.jsonl
  $R map --grid $G $W --heldout "${N_TEST:-40}" --seed 1101 --out $M/gm42_l6_tc_test.jsonl
  $R map --grid $G $W --heldout "${N_TEST_B:-120}" --seed 1109 --out $M/gm42_l6_tc_test_b.jsonl
  $R map --grid $G $W --heldout "${N_TEST_G:-180}" --seed 1901 --out $M/gm42_l6_tc_test_g.jsonl
  $R map --grid $D $W --heldout "${N_DEMO:-16}" --seed 1404 --out $M/gm42_l6_tc_fit_demo_region.jsonl
  $R map --grid $G $W --heldout "${N_FIT_B:-18}" --seed 1305 --out $M/gm42_l6_tc_fit_b.jsonl
  $R map --grid $G $W --heldout "${N_FIT_C:-27}" --seed 1306 --out $M/gm42_l6_tc_fit_c.jsonl
  $R map --grid $G $W --heldout "${N_FIT:-400}" --seed 1303 --out $M/gm42_l6_tc_fit.jsonl
  $R map --grid $G $W --heldout "${N_FIT_D:-412}" --seed 1307 --out $M/gm42_l6_tc_fit_d.jsonl
  $R map --grid $G $W --heldout "${N_FIT_E:-400}" --seed 1308 --out $M/gm42_l6_tc_fit_e.jsonl
  $R map --grid $G $W --heldout "${N_FIT_F:-1000}" --seed 1310 --out $M/gm42_l6_tc_fit_f.jsonl
  $R map --grid $H $W --heldout "${N_FIT_G:-300}" --seed 1502 --out $M/gm42_l6_tc_fit_g_high_overlap.jsonl
  $R map --grid $S $W --heldout "${N_FIT_I:-200}" --seed 1804 --out $M/gm42_l6_tc_fit_i_low_speed_high_map.jsonl
fi
FIT=$(ls $M/gm42_l6_tc_fit*.jsonl)
# shellcheck disable=SC2086
TEST="$M/gm42_l6_tc_test.jsonl $M/gm42_l6_tc_test_b.jsonl"
# NO_TEST=1: fit without reading any test file (no --test, no report on them; the tables and the id are the
# same, the provenance then has no test_stats): for a helper choosing on validation before the test is read
if [ "${NO_TEST:-0}" = 1 ]; then TEST_ARGS=""; else TEST_ARGS="--test $TEST"; fi
# SEARCH=s9c (the default, the shipped calibration since session 9c): the whole search of session 9 with the
# correction candidates extended by offsets on A0+A1+A2 and smoothing 0.1 / 0.3 (tools/rtmodel_highmap_study.py
# --full-fit; docs/rtmodel.md, "Session 9c"; about 7 min wall at load 7); FIXED_SMOOTH=1: the smooth stage held
# at split_quad / cutoff 0.5 / 150 rpm (the three ridges ranked; the same choice and id here, 2.5 min);
# SEARCH=s9: the session-9 search (the shipped correction list). CORR_CUT (default 0.5 = session 9c's
# bd549e497675; 0.6 session 10's candidate, not shipped): the correction table and the domain limit fitted to the points with true RGF up to it
# (the smooth stage keeps its own cutoff, 0.5), output limit ranked among none / 0.5 / CORR_CUT. FLOOR_POINT
# (default auto, session 11, `gm42_l6-flow-342cdf858f2d`): the pointwise P_int floor, `rgf rtmodel fit
# --floor-rgf-point`, ranked on seed 1501 among none / 0.2 / 0.25 / 0.3 at the final domain step; none gives
# session 10's `gm42_l6-flow-bf2f2cc55536`
if [ "${SEARCH:-s9c}" = s9c ]; then
  if [ "${NO_TEST:-0}" = 1 ]; then RT=""; else RT="--report-test"; fi
  if [ "${FIXED_SMOOTH:-0}" = 1 ]; then FS="--fixed-smooth"; else FS=""; fi
  # shellcheck disable=SC2086
  $PY tools/rtmodel_highmap_study.py --full-fit "$OUT" $FS $RT --correction-max-rgf "${CORR_CUT:-0.5}" \
    --floor-rgf-point "${FLOOR_POINT:-auto}"
else
  # shellcheck disable=SC2086
  $R fit --data $FIT --grid $G --smooth auto --form flow --validation $M/gm42_l6_tc_validation_b.jsonl \
    --speed-bandwidth auto --correction auto $TEST_ARGS --out "$OUT"
fi
if [ "${NO_TEST:-0}" != 1 ]; then
  # shellcheck disable=SC2086
  $R report --calibration "$OUT" --heldout $TEST --store --plot "${OUT%.json}_accuracy.png"
fi
