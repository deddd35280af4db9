#!/usr/bin/env bash
# Per-world actors (the default profile, 8000 episodes, seed 1, as scripts/general) on V1 worlds at K = 10, then their 25 realizations.
set -euo pipefail
cd /work/main
B=/work/runs/tdctm-pc2
for w in "$@"; do
  c=${w%-*}; s=${w#*-}
  d=/work/runs/pw/$c-$s-K10
  $B train --episodes 8000 --out $d --set progress=false --preset $c --city-seed $s --gt-seed $s --K 10 --set seed=1 --set checkpoint_every=500 > $d.log 2>&1 || true
  $B compare --solvers "ddpg:checkpoint=$d/actor.bin" --preset $c --city-seed $s --gt-seed $s --K 10 --realizations 25 --out $d-eval --quiet --no-trajectories --jobs 1 > /dev/null 2>&1
done
echo done
