#!/bin/bash
# usage: fly.sh OUT EXTRA_OPTS  (env passes through)
cd /work/main
B=${TDCTM_BIN:-/work/runs/tdctm-shrink}
G="ddpg:checkpoint=docs/experiments/S20-general-lookahead-30k/K25-s1/actor.bin:rotate=true:path=true:approach=true:lookahead=true:stay_inside=true$2"
$B compare --solvers "$G" --K 10,15,20,25,30,35,40 --realizations 25 --out $1/paper --quiet --no-trajectories --jobs 1 >/dev/null 2>&1
$B compare --solvers "$G" --preset paper --city-seed 101 --gt-seed 101 --K 10,25,40 --realizations 25 --out $1/paper-101 --quiet --no-trajectories --jobs 1 >/dev/null 2>&1
$B compare --solvers "$G" --preset urban --city-seed 101 --gt-seed 101 --K 10,25,40 --realizations 25 --out $1/urban-101 --quiet --no-trajectories --jobs 1 >/dev/null 2>&1
python3 /work/runs/ratio.py $1
