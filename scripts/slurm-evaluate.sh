#!/usr/bin/env bash
# A Table I sweep as a Slurm job array: task I of N runs `swarmcast evaluate --shard I/N` into
# $OUT/shard-I, and a job that waits for the whole array merges the shards into $OUT, whose
# summary.json equals the unsharded run's bit for bit (every episode's seed depends on the seed,
# the scenario and the instance only).
#
# Submit from a login node with `swarmcast` on the PATH of the compute nodes:
#   OUT=$HOME/sweeps/table1 SHARDS=16 scripts/slurm-evaluate.sh
# Any `evaluate` flags go in EVALUATE_ARGS (the default is the paper's Table I sweep).
# Without Slurm (`sbatch` missing) it runs the same shards one after another here, which is how
# the script itself is tested.
set -euo pipefail
: "${OUT:?set OUT to the output folder of the sweep}"
SHARDS="${SHARDS:-8}"
EVALUATE_ARGS="${EVALUATE_ARGS:---scenario symmetric-swap asymmetric-swap pairwise-swap random-moving --planner centralized cvm bvc rnn --instances 50 --seed 0}"
SWARMCAST="${SWARMCAST:-swarmcast}"
mkdir -p "$OUT"

shard_dirs() { for ((i = 0; i < SHARDS; i++)); do printf '%s ' "$OUT/shard-$i"; done; }

if command -v sbatch >/dev/null; then
  # One task per shard, one core each (a sweep is many single-threaded episodes).
  array=$(sbatch --parsable --job-name=swarmcast-shard --array="0-$((SHARDS - 1))" \
    --cpus-per-task=1 --output="$OUT/shard-%a.log" \
    --wrap="RAYON_NUM_THREADS=1 $SWARMCAST evaluate $EVALUATE_ARGS --shard \$SLURM_ARRAY_TASK_ID/$SHARDS --out $OUT/shard-\$SLURM_ARRAY_TASK_ID")
  merge=$(sbatch --parsable --job-name=swarmcast-merge --dependency="afterok:$array" \
    --output="$OUT/merge.log" --wrap="$SWARMCAST merge $(shard_dirs) --out $OUT/merged")
  echo "submitted shards as job $array and the merge as job $merge; the result: $OUT/merged/summary.json"
else
  for ((i = 0; i < SHARDS; i++)); do
    # shellcheck disable=SC2086 # EVALUATE_ARGS is a list of flags
    "$SWARMCAST" evaluate $EVALUATE_ARGS --shard "$i/$SHARDS" --out "$OUT/shard-$i"
  done
  # shellcheck disable=SC2046
  "$SWARMCAST" merge $(shard_dirs) --out "$OUT/merged"
fi
