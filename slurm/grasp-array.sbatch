#!/usr/bin/env bash
# One shard of a seagrasp experiment as a Slurm job-array task: task K of an array
# --array=0-(N−1) runs the trials k with k mod N = K (`--shard K/N`) and logs each finished
# trial to $OUT/trials-K-of-N.jsonl. With --resume a requeued or restarted task continues its
# own log; SIGTERM (scancel, the time limit) stops it with the finished trials logged.
# slurm/run-array.sh submits it and merges the shards; by hand:
#
#   sbatch --array=0-3 --export=ALL,TRIALS=1000,SEED=1,OUT=$PWD/runs/g1 slurm/grasp-array.sbatch
#   seagrasp experiment merge runs/g1/trials-*-of-4.jsonl
#
# Environment: OUT (required, shared by the shards), TRIALS (1000), SEED (1), EXPERIMENT
# (grasp; also distance, amphora), SEAGRASP (the binary; `seagrasp` on PATH), EXTRA (more
# options of the experiment, such as "--turbidity-max 0.6").
#SBATCH --job-name=seagrasp-grasp
#SBATCH --cpus-per-task=1
#SBATCH --requeue
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
: "${OUT:?set OUT to the folder the shards share}"
shard="$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT"
# Trials run on as many threads as the task has CPUs.
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
mkdir -p "$OUT"
echo "task $SLURM_ARRAY_TASK_ID on $(hostname): ${EXPERIMENT:-grasp} --shard $shard, started $(date -Is)"
# shellcheck disable=SC2086 # EXTRA is a list of options
"${SEAGRASP:-seagrasp}" experiment "${EXPERIMENT:-grasp}" \
    --trials "${TRIALS:-1000}" --seed "${SEED:-1}" ${EXTRA:-} \
    --shard "$shard" --out "$OUT" --resume --json \
    >"$OUT/shard-$SLURM_ARRAY_TASK_ID-of-$SLURM_ARRAY_TASK_COUNT.json"
echo "task $SLURM_ARRAY_TASK_ID finished $(date -Is)"
