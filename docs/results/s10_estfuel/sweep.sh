#!/bin/bash
# the estimator's own wall-film fraction swept (independent truth: the cell keeps its 0.5):
# sweep.sh 02|08 -> est_fw<fw>_<engine>_independent.json; the config/ copy has port_fuel.model film
# and wall_film_fraction 0.2 / 0.8 in gm42_l6.yaml and gdi16_i4.yaml, nothing else changed
cd "$(dirname "$0")/../../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=231 RGF_CONFIG_DIR=/tmp/w10a_cfg$1
for s in g gm; do
  case $s in
    gm) e=gm42_l6; f=config/cases/gm42_l6.yaml;;
    g) e=gdi16_i4; f=config/devsets/gdi16_i4.yaml;;
  esac
  o=docs/results/s10_estfuel/est_fw$1_${e}_independent
  [ -s $o.json ] && continue
  nice -n 10 .venv/bin/rgf intrinsic --engine $e --cases-file $f --truth independent --json --workers 1 > $o.json 2> $o.log
done
