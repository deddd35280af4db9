#!/bin/bash
# A Slurm batch script for a sweep over nodes (an example, not run on this machine).
# Every rank is one tdctm process; ranks share the work units of `compare` (trainings and
# plannings, then runs) dynamically, and rank 0 writes the output folder. The output folder and
# DDPG's cache ($XDG_CACHE_HOME/tdctm or ~/.cache/tdctm by default; set ddpg:cache_dir=DIR) must be on a file system every node sees.
#
#   sbatch scripts/slurm-compare.sbatch
#
#SBATCH --job-name=tdctm-sweep
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=8
#SBATCH --time=02:00:00
#SBATCH --output=tdctm-sweep-%j.log
set -euo pipefail
cd "$SLURM_SUBMIT_DIR"
# One rank per node, each with --jobs threads of its own (runs in parallel inside a rank).
srun --mpi=pmix tdctm compare --solvers ddpg,aco,scan,ompl --K 10,15,20,25,30,35,40 \
  --realizations 25 --jobs "$SLURM_CPUS_PER_TASK" --out "results-sweep-$SLURM_JOB_ID"
# Interrupted or out of time? The same command with --resume continues where it stopped:
#   srun --mpi=pmix tdctm compare ... --out results-sweep-JOBID --resume
# (With OpenMPI's launcher instead of srun: mpirun -n 4 --map-by node tdctm compare ...)
