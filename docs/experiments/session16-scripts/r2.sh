#!/usr/bin/env bash
# R2: the shipped per-world recipe (R-stall10: stall=10, 8000 episodes) at the paper's K = 10, another seed: the spread of issue 17's reference there.
set -euo pipefail
cd /work/main
TDCTM_BIN=/work/runs/tdctm-s20 scripts/ddpg_experiment R2-perworld-K10-seeds 10 8000 $1 stall=10:threads=1
echo done
