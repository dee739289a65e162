#!/usr/bin/env bash
# Generate one kennel dataset with a Slurm job array: task i writes shard i/N
# into the shared OUT; the last step indexes it once all tasks are done.
#
#   sbatch --array=0-15 deploy/slurm-array.sh /shared/kennel-out configs/default.toml
#   sbatch --dependency=afterok:<array job id> --wrap "kennel index /shared/kennel-out"
#
#SBATCH --job-name=kennel
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=12:00:00
set -euo pipefail
OUT=${1:?usage: slurm-array.sh OUT [CONFIG]}
CONFIG=${2:-}
N=${SLURM_ARRAY_TASK_COUNT:?run as an array job (sbatch --array=0-N)}
I=${SLURM_ARRAY_TASK_ID:?}
args=(generate --out "$OUT" --shard "$I/$N" --resume --threads "${SLURM_CPUS_PER_TASK:-1}")
[ -n "$CONFIG" ] && args+=(--config "$CONFIG")
# mimalloc keeps freed buffers for the next frame (3-4 % faster; README, Performance)
export MIMALLOC_PURGE_DELAY=${MIMALLOC_PURGE_DELAY:--1}
# --resume makes a requeued task continue where it stopped
exec kennel "${args[@]}"
