#!/bin/bash
# usage: v1.sh OUT EXTRA_OPTS  (env passes through); 6 fresh worlds, 2 at a time
cd /work/main
B=${TDCTM_BIN:-/work/runs/tdctm-la}
G="ddpg:checkpoint=results/models/general-f6f4e49a7292ff9e-0355875f.actor:rotate=true:path=true:approach=true:lookahead=true:stay_inside=true:path_exact=14$2"
for c in paper urban; do
  for s in 202 303 404; do
    $B compare --solvers "$G" --preset $c --city-seed $s --gt-seed $s --K 10,20,30,40 --realizations 25 --out $1/$c-$s --quiet --no-trajectories --jobs 1 >/dev/null 2>&1 &
  done
  wait
done
python3 /work/runs/v1cmp.py $1 $V1BASE
