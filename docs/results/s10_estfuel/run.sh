#!/bin/bash
# usage: run.sh TRUTH SETS...   (sets: gm g dd); writes est_<engine>_<truth>.json/.log here
# the est_* files were measured with port_fuel.model: film in config/engines/gm42_l6.yaml and
# gdi16_i4.yaml (the shipped default is manifold_vapour); base_diesel05_sc_*: s10-film eb37d4e (/tmp/w10a_base.sh there)
cd "$(dirname "$0")/../../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=231
truth=$1; shift
for s in "$@"; do
  case $s in
    gm) e=gm42_l6; f=config/cases/gm42_l6.yaml;;
    g) e=gdi16_i4; f=config/devsets/gdi16_i4.yaml;;
    dd) e=diesel05_sc; f=config/devsets/diesel05_sc.yaml;;
  esac
  o=docs/results/s10_estfuel/${PREFIX:-est}_${e}_${truth}
  [ -s $o.json ] && continue
  nice -n 10 .venv/bin/rgf intrinsic --engine $e --cases-file $f --truth $truth --json --workers 1 > $o.json.tmp 2> $o.log && mv $o.json.tmp $o.json
done
