# Dense fit points at large exhaust retard and large valve overlap at part to full load (issue 11,
# session 9). Why here (diagnosis on the seed-1501 validation set, docs/rtmodel.md "Session 9"):
# the in-range points off by more than 1 % RGF sit at a threshold overlap of 90-155 deg, the points
# flagged for lack of support at 138-184 deg, and the largest test error of session 8 (+7.7 % RGF,
# 32/95 deg, MAP 0.97 bar) at large exhaust retard with true RGF below the fitted cutoff: there a late
# EVC re-breathes exhaust drawn back by the descending piston, a regime the fit maps cover thinly
# (of the fit points at exhaust retard 75-100 deg and MAP 0.75-0.99 bar, 119 run with RGF <= 0.5).
# Engineering choices:
#  - overlap 100-180 deg (`overlap_deg`: draws outside are discarded, the rest stays uniform in the
#    box): below 100 deg the validation error is already small, above 180 deg almost nothing runs
#    (7 of 159 drawn fit points);
#  - exhaust retard 40-100 deg: the late-EVC share of that overlap band;
#  - MAP 0.60-0.99 bar: at 140-180 deg of overlap only 31 of 406 fit points below 0.75 bar ran with
#    RGF <= 0.5, and a point that does not converge costs several times one that does;
#  - speed, intake advance and P_exh as the whole running-domain box (gm42_l6_domain.yaml).
# `rgf rtmodel map --grid THIS --heldout N --seed 1703`. Fit points only.
engine: gm42_l6
rpm: [1000, 3000]
intake_phase_deg: [0, 90]
exhaust_phase_deg: [40, 100]
p_int_bar: [0.60, 0.99]
p_exh_bar: [1.00, 1.10]
overlap_deg: [100, 180]
