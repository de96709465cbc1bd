#!/usr/bin/env bash
# Usage: bash slurm_shards.sh TASK N OUTDIR
# Submits N shard jobs (array 0..N-1) and one merge job depending on them.
set -euo pipefail
TASK=$1; N=$2; OUT=$3
BIN=${GRASPSYNTH:-graspsynth}   # path to the release binary on the cluster
mkdir -p "$OUT/logs"
ARRAY=$(sbatch --parsable --array=0-$((N-1)) --cpus-per-task=4 --time=02:00:00 \
  --job-name=grasp-shard --output="$OUT/logs/shard_%a.log" \
  --wrap="$BIN solve $TASK --shard auto/$N --threads 4 --quiet --out $OUT/shard_\$SLURM_ARRAY_TASK_ID")
sbatch --dependency=afterok:$ARRAY --job-name=grasp-merge --output="$OUT/logs/merge.log" \
  --wrap="$BIN merge $OUT/shard_*/table.json --out $OUT/merged"
echo "shards: job $ARRAY; merged table: $OUT/merged/table.json"
