#!/bin/bash
# A crowd run fanned out as a Slurm job array: task I plays shard I of N,
# then one dependent job merges the shards into the crowd's results.
#
#   mkdir -p runs/crowd-shards && sbatch deploy/slurm-crowd.sh   # the array, then the merge
#
#SBATCH --job-name=affcore-crowd
#SBATCH --array=0-7
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=02:00:00
#SBATCH --output=runs/crowd-shards/slurm-%A_%a.out
set -euo pipefail

SHARDS=8                               # keep equal to the --array size
SCENARIO=${SCENARIO:-scenarios/crowd.toml}
OUT=${OUT:-runs/crowd-shards}

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "submit with sbatch" >&2
  exit 1
fi

affcore run "$SCENARIO" \
  --threads "$SLURM_CPUS_PER_TASK" \
  --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" \
  --out "$OUT/shard-$SLURM_ARRAY_TASK_ID"

# The first task submits the merge, to run once every task has succeeded.
if [ "$SLURM_ARRAY_TASK_ID" = 0 ]; then
  sbatch --dependency="afterok:$SLURM_ARRAY_JOB_ID" --job-name=affcore-merge \
    --wrap "affcore merge --out $OUT/merged $OUT/shard-*"
fi
