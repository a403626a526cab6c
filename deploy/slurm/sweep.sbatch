#!/usr/bin/env bash
# One shard of a cpnav sweep as a Slurm array task: shard i/n with i = SLURM_ARRAY_TASK_ID and
# n = CPNAV_SHARDS, else the array's largest index + 1 (so one failed shard reruns with
# `sbatch --array=5`, given CPNAV_SHARDS=8). Submit from the workspace root:
#
#   sbatch --array=0-7 deploy/slurm/sweep.sbatch            # rrt-eval in 8 shards
#   CPNAV_TASK=planner-table sbatch --array=0-3 deploy/slurm/sweep.sbatch
#
# then join the shards (or submit deploy/slurm/merge.sbatch with --dependency=afterok:JOB):
#
#   cargo xtask merge results/rrt-eval/shards
#
# Environment (all optional):
#   CPNAV_XTASK  the xtask command (default: the release build `cargo run --release -q -p xtask --`)
#   CPNAV_TASK   rrt-eval (default) or planner-table
#   CPNAV_OUT    folder of the shard files (default results/$CPNAV_TASK/shards)
#   CPNAV_ARGS   further options of the task (e.g. "--seeds 400 --no-timings")
#   CPNAV_SHARDS the number of shards n (default SLURM_ARRAY_TASK_MAX + 1)
#SBATCH --job-name=cpnav-sweep
#SBATCH --cpus-per-task=1
#SBATCH --output=cpnav-sweep-%A_%a.out
set -euo pipefail

: "${SLURM_ARRAY_TASK_ID:?submit with sbatch --array=0-(n-1)}"
: "${SLURM_ARRAY_TASK_MAX:?submit with sbatch --array=0-(n-1)}"
task="${CPNAV_TASK:-rrt-eval}"
out="${CPNAV_OUT:-results/$task/shards}"
xtask="${CPNAV_XTASK:-cargo run --release -q -p xtask --}"
threads="${SLURM_CPUS_PER_TASK:-1}"

start=$(date +%s.%N)
# shellcheck disable=SC2086 # CPNAV_XTASK and CPNAV_ARGS are word lists
# the shard count: CPNAV_SHARDS, else the array's largest index + 1 (SLURM_ARRAY_TASK_COUNT
# is the number of tasks submitted, 1 when one failed shard is rerun with --array=5)
shards="${CPNAV_SHARDS:-$((SLURM_ARRAY_TASK_MAX + 1))}"
$xtask "$task" --shard "$SLURM_ARRAY_TASK_ID/$shards" --out "$out" \
  --threads "$threads" ${CPNAV_ARGS:-}
end=$(date +%s.%N)
echo "cpnav-shard $SLURM_ARRAY_TASK_ID/$shards seconds $(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.2f", b - a }')"
