# the six figures of variant N (near); variant P: the same with "near" -> "bead" (file tags and mode)
cd "$(git rev-parse --show-toplevel)"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-208}
D=docs/results/s11_bead
S=$D/scripts/bead_trial.py
run() { [ -s $D/$1.jsonl ] && [ $(wc -l < $D/$1.jsonl) -eq $2 ] && return; nice -n 10 .venv/bin/python $S "${@:3}" > $D/$1.jsonl 2> $D/$1.err; }
run trial_gm_shared_near 26 gm42_l6 shared "out/rec/gm42_l6_case*_shared_64059b3753566c07.npz" 0.000511 6 near &
run trial_gm_ind_near 26 gm42_l6 independent "out/rec/gm42_l6_case*_independent_64059b3753566c07.npz" 0.000511 6 near
wait
run trial_dd_ind_near 8 diesel05_sc independent "out/rec/diesel05_sc_*_independent_64059b3753566c07.npz" 0.000234 6 near &
run trial_g_ind_near 10 gdi16_i4 independent "out/rec/gdi16_i4_*_independent_64059b3753566c07.npz" 0.000309 6 near
wait
run trial_dd_shared_near 8 diesel05_sc shared "out/rec/diesel05_sc_*_shared_64059b3753566c07.npz" 0.000234 6 near &
run trial_g_shared_near 10 gdi16_i4 shared "out/rec/gdi16_i4_*_shared_64059b3753566c07.npz" 0.000309 6 near
wait
echo done
