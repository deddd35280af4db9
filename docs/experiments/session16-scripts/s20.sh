#!/usr/bin/env bash
# S20: S17 recipe, 30 000 episodes instead of 10 000; flown (as shipped) with path_exact=14 on the 13 rows and the V1 worlds.
set -euo pipefail
cd /work/main
seed=$1; name=S20-general-lookahead-30k
opts=general=true:stay_inside=true:keep_best=true:rotate=true:path=true:approach=true:lookahead=true
TDCTM_BIN=/work/runs/tdctm-s20 scripts/ddpg_experiment $name 25 30000 $seed $opts:threads=1
d=docs/experiments/$name
spec="ddpg:checkpoint=$d/K25-s$seed/actor.bin:$opts:path_exact=14"
/work/runs/tdctm-s20 compare --solvers "$spec" --K 10,15,20,25,30,35,40 --realizations 25 --out $d/paper-worlds-s$seed --quiet --no-trajectories --jobs 1
for c in paper urban; do
  /work/runs/tdctm-s20 compare --solvers "$spec" --preset $c --city-seed 101 --gt-seed 101 --K 10,25,40 --realizations 25 --out $d/$c-seed101-s$seed --quiet --no-trajectories --jobs 1
  for s in 202 303 404; do
    /work/runs/tdctm-s20 compare --solvers "$spec" --preset $c --city-seed $s --gt-seed $s --K 10,20,30,40 --realizations 25 --out $d/v1-$c-$s-s$seed --quiet --no-trajectories --jobs 1
  done
done
echo done
