#!/bin/bash
cd /work/w10a-base
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=231 PYTHONPATH=/work/w10a-base
# the base (s10-film) in a detached worktree of eb37d4e at /work/w10a-base (git worktree add --detach
# /work/w10a-base s10-film; removed after the runs), with this worktree's venv
O=/work/w10a/docs/results/s10_estfuel
for t in independent shared; do
  o=$O/base_diesel05_sc_$t
  [ -s $o.json ] && continue
  nice -n 10 /work/w10a/.venv/bin/python -m residual_estimator_ros.cli intrinsic --engine diesel05_sc --cases-file config/devsets/diesel05_sc.yaml --truth $t --json --workers 1 > $o.json.tmp 2> $o.log && mv $o.json.tmp $o.json
done
