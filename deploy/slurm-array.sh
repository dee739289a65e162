#!/usr/bin/env bash
# Generate one kennel dataset with a Slurm job array: array task k (counted
# from the array's first index) writes shard k/N into the shared OUT, N being
# the array's size; shards are whole sequences, so N beyond the config's
# `dataset.sequences` only adds idle tasks. The last shard to finish indexes
# the dataset; otherwise run `kennel index OUT` once all tasks are done.
#
#   sbatch --array=0-5 deploy/slurm-array.sh /shared/kennel-out configs/default.toml
#   sbatch --dependency=afterok:<array job id> --wrap "kennel index /shared/kennel-out"
#
#SBATCH --job-name=kennel
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=12:00:00
set -euo pipefail
OUT=${1:?usage: slurm-array.sh OUT [CONFIG]}
CONFIG=${2:-}
ID=${SLURM_ARRAY_TASK_ID:?run as an array job (sbatch --array=0-5 ...)}
MIN=${SLURM_ARRAY_TASK_MIN:?}
MAX=${SLURM_ARRAY_TASK_MAX:?}
if [ "${SLURM_ARRAY_TASK_STEP:-1}" != 1 ]; then
    echo "slurm-array.sh: the array must be a plain range (--array=A-B), not a step of ${SLURM_ARRAY_TASK_STEP}" >&2
    exit 2
fi
N=$((MAX - MIN + 1))
I=$((ID - MIN))
args=(generate --out "$OUT" --shard "$I/$N" --resume --threads "${SLURM_CPUS_PER_TASK:-1}")
[ -n "$CONFIG" ] && args+=(--config "$CONFIG")
# mimalloc keeps freed buffers for the next frame (3-4 % faster; README, Performance)
export MIMALLOC_PURGE_DELAY=${MIMALLOC_PURGE_DELAY:--1}
# --resume makes a requeued task continue where it stopped; Slurm's SIGTERM
# (time limit, preemption) stops it after the frames in flight
exec kennel "${args[@]}"
