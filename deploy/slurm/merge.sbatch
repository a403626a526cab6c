#!/usr/bin/env bash
# Joins the shards of deploy/slurm/sweep.sbatch once the array is done:
#   job=$(sbatch --parsable --array=0-7 deploy/slurm/sweep.sbatch)
#   sbatch --dependency=afterok:$job deploy/slurm/merge.sbatch
#SBATCH --job-name=cpnav-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=cpnav-merge-%j.out
set -euo pipefail
task="${CPNAV_TASK:-rrt-eval}"
out="${CPNAV_OUT:-results/$task/shards}"
xtask="${CPNAV_XTASK:-cargo run --release -q -p xtask --}"
# shellcheck disable=SC2086
$xtask merge "$out" ${CPNAV_MERGE_ARGS:-}
