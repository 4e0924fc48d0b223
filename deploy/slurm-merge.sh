#!/bin/bash
# The merge of a sharded crowd (submitted by deploy/slurm-crowd.sh's first
# task, to run after the whole array): the crowd's results.json,
# sessions.csv and report.md in OUT/merged, once every shard has finished;
# otherwise it names the shards that did not and fails, and those shards
# rerun with `sbatch --array=LIST deploy/slurm-crowd.sh SCENARIO SHARDS OUT`
# (whose first task submits a new merge).
#
#   deploy/slurm-merge.sh SCENARIO SHARDS OUT
#SBATCH --job-name=affcore-merge
set -euo pipefail

SCENARIO=$1
SHARDS=$2
OUT=$3
AFFCORE=${AFFCORE:-affcore}

missing=()
shards=()
for ((i = 0; i < SHARDS; i++)); do
  shards+=("$OUT/shard-$i")
  [ -f "$OUT/shard-$i/crowd-shard.json" ] || missing+=("$i")
done
if [ ${#missing[@]} -gt 0 ]; then
  list=$(IFS=,; echo "${missing[*]}")
  echo "affcore-merge: shard(s) $list of $SHARDS did not finish (no $OUT/shard-I/crowd-shard.json);" \
    "rerun them with: sbatch --array=$list deploy/slurm-crowd.sh $SCENARIO $SHARDS $OUT" >&2
  exit 1
fi
exec "$AFFCORE" merge --out "$OUT/merged" "${shards[@]}"
