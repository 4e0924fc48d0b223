#!/bin/bash
# A crowd run fanned out as a Slurm job array: task I plays shard I of
# SHARDS; the array's first task submits the merge (deploy/slurm-merge.sh),
# which runs once every task has ended and merges the shards into the
# crowd's results, or names the shards that did not finish and fails.
#
#   sbatch --array=0-7 deploy/slurm-crowd.sh scenarios/crowd.toml 8 runs/crowd
#   sbatch --array=3 deploy/slurm-crowd.sh scenarios/crowd.toml 8 runs/crowd   # shard 3 again
#
# Arguments: SCENARIO SHARDS OUT (defaults scenarios/crowd.toml, 8,
# runs/crowd-shards); shard I goes to OUT/shard-I, the merged crowd to
# OUT/merged, the merge's log to OUT/merge-JOBID.out. Submit from the folder
# that holds deploy/ (or set AFFCORE_DEPLOY to it). AFFCORE names the
# binary (default: affcore on the PATH). The directives below are a real
# cluster's defaults; options on the sbatch command line replace them.
#
# Preemption and time limits: Slurm sends SIGTERM before it kills a job
# (on preemption, and here 120 s before the time limit). affcore, exec'd
# as the batch step, stops at its next chunk, keeps the sessions the shard
# finished (OUT/shard-I/crowd-progress.json) and exits 143; the requeued
# job (--requeue; or `scontrol requeue JOB_I`, or the same sbatch again)
# continues from them with --resume, and the merged crowd is the one an
# uninterrupted run gives.
#SBATCH --job-name=affcore-crowd
#SBATCH --array=0-7
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=02:00:00
#SBATCH --output=slurm-%x-%A_%a.out
#SBATCH --open-mode=append
#SBATCH --requeue
#SBATCH --signal=B:TERM@120
set -euo pipefail

SCENARIO=${1:-scenarios/crowd.toml}
SHARDS=${2:-8}
OUT=${3:-runs/crowd-shards}
AFFCORE=${AFFCORE:-affcore}
DEPLOY=${AFFCORE_DEPLOY:-${SLURM_SUBMIT_DIR:-.}/deploy}

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "submit with sbatch --array=0-$((SHARDS - 1)) $0 $SCENARIO $SHARDS $OUT" >&2
  exit 2
fi
task=$SLURM_ARRAY_TASK_ID
if [ "$task" -ge "$SHARDS" ]; then
  echo "affcore-crowd: task $task is outside shards 0..$((SHARDS - 1)) (SHARDS = $SHARDS)" >&2
  exit 2
fi
mkdir -p "$OUT"

# The array's first task submits the merge before playing its shard, so
# that a failing shard (this one included) still gets a merge that says so.
if [ "$task" = "${SLURM_ARRAY_TASK_MIN:-0}" ]; then
  merge=$(sbatch --parsable --dependency="afterany:$SLURM_ARRAY_JOB_ID" \
    --job-name=affcore-merge --cpus-per-task=1 --mem=2G --time=00:30:00 \
    --output="$OUT/merge-%j.out" "$DEPLOY/slurm-merge.sh" "$SCENARIO" "$SHARDS" "$OUT")
  echo "affcore-crowd: merge job $merge runs after array job $SLURM_ARRAY_JOB_ID"
fi

exec "$AFFCORE" run "$SCENARIO" \
  --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --shard "$task/$SHARDS" \
  --out "$OUT/shard-$task" \
  --resume
