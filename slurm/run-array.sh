#!/usr/bin/env bash
# Runs a seagrasp experiment as a Slurm job array of N shards (slurm/grasp-array.sbatch),
# waits for every task, then merges the shards' trial logs into the report the unsharded run
# prints: OUT/merged.json (and OUT/merged/report.json), the text form on stdout.
#
#   slurm/run-array.sh --shards 4 --trials 1000 --seed 1 --out runs/grasp-1000
#   slurm/run-array.sh --experiment distance --shards 8 --trials 200 --out runs/d200 \
#       --extra "--turbidity-max 0.6"
#
# The binary is $SEAGRASP, else target/release/seagrasp of this checkout, else `seagrasp` on
# PATH. A cluster on this machine: sudo slurm/start-local-slurm.sh.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
shards=4 trials=1000 seed=1 experiment=grasp out="" extra=""
while [[ $# -gt 0 ]]; do
    case $1 in
        --shards) shards=$2; shift 2 ;;
        --trials) trials=$2; shift 2 ;;
        --seed) seed=$2; shift 2 ;;
        --experiment) experiment=$2; shift 2 ;;
        --out) out=$2; shift 2 ;;
        --extra) extra=$2; shift 2 ;;
        -h | --help) sed -n '2,12p' "$0"; exit 0 ;;
        *) echo "run-array.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done
[[ -n $out ]] || { echo "run-array.sh: --out DIR is required" >&2; exit 2; }
mkdir -p "$out"
out=$(cd "$out" && pwd)
bin=${SEAGRASP:-}
if [[ -z $bin ]]; then
    if [[ -x $here/../target/release/seagrasp ]]; then
        bin=$(cd "$here/../target/release" && pwd)/seagrasp
    else
        bin=$(command -v seagrasp)
    fi
fi
echo "submitting $experiment: $trials trials (seed $seed) in $shards shards, logs in $out"
t0=$(date +%s)
# --wait: sbatch returns when every array task has ended, with a failing status if any failed.
sbatch --wait --array="0-$((shards - 1))" --job-name="seagrasp-$experiment" \
    --output="$out/slurm-%A_%a.out" \
    --export="ALL,SEAGRASP=$bin,EXPERIMENT=$experiment,TRIALS=$trials,SEED=$seed,OUT=$out,EXTRA=$extra" \
    "$here/grasp-array.sbatch"
t1=$(date +%s)
echo "array finished in $((t1 - t0)) s; merging"
logs=()
for k in $(seq 0 $((shards - 1))); do
    logs+=("$out/trials-$k-of-$shards.jsonl")
done
"$bin" experiment merge "${logs[@]}" --json --out "$out/merged" >"$out/merged.json"
"$bin" experiment merge "${logs[@]}"
echo "wall time: $((t1 - t0)) s for the array; merged report: $out/merged.json"
