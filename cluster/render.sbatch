#!/bin/bash
# One share of an animation per array task (docs/cluster.md):
#   sbatch --array=0-$((N - 1)) cluster/render.sbatch SCENE A..B N OUTDIR [OPTIONS...]
# Task i renders the frames k of A..B (inclusive) with (k - A) mod N = i to
# OUTDIR/<scene>.<k>.png and .exr at the time k / FPS; OPTIONS go to
# `cloudref render` (e.g. --width 1920 --height 1080). Environment: CLOUDREF
# (the binary, default cloudref on PATH), FPS (24).
#SBATCH --job-name=cloudref-anim
#SBATCH --cpus-per-task=16
#SBATCH --time=24:00:00
#SBATCH --requeue
#SBATCH --open-mode=append

set -euo pipefail
[ $# -ge 4 ] || { echo "usage: sbatch --array=0-<N-1> $0 SCENE A..B N OUTDIR [OPTIONS...]" >&2; exit 2; }
scene=$1 frames=$2 n=$3 out=$4
shift 4
i=${SLURM_ARRAY_TASK_ID:?submit as a job array: sbatch --array=0-$((n - 1))}
[ "$i" -lt "$n" ] || { echo "array task $i is not below the shard count $n" >&2; exit 2; }
stem=$(basename "$scene" .toml)
mkdir -p "$out"
srun --ntasks=1 "${CLOUDREF:-cloudref}" --threads "${SLURM_CPUS_PER_TASK:-1}" render "$scene" \
    --frames "$frames" --fps "${FPS:-24}" --shard "$i/$n" \
    -o "$out/$stem.png" --exr "$out/$stem.exr" --json "$@"
