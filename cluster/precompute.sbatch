#!/bin/bash
# One shard of a transport table per array task (docs/cluster.md):
#   sbatch --array=0-$((N - 1)) cluster/precompute.sbatch GRID N OUTDIR
# GRID: a preset (ci, default, fine) or a grid TOML file; N: the shard count
# (task i computes the cells c with c mod N = i); OUTDIR: gets
# parts/transport.ctt.shard-i-of-N. Environment: CLOUDREF (the binary, default
# cloudref on PATH), SEED (1), CHECKPOINT_EVERY_S (30). A requeued or rerun
# task (cluster/retry-shard.sh) continues from its checkpoint.
#SBATCH --job-name=cloudref-tables
#SBATCH --cpus-per-task=16
#SBATCH --mem=4G
#SBATCH --time=24:00:00
#SBATCH --requeue
#SBATCH --open-mode=append

set -euo pipefail
[ $# -eq 3 ] || { echo "usage: sbatch --array=0-<N-1> $0 GRID N OUTDIR" >&2; exit 2; }
grid=$1 n=$2 out=$3
i=${SLURM_ARRAY_TASK_ID:?submit as a job array: sbatch --array=0-$((n - 1))}
[ "$i" -lt "$n" ] || { echo "array task $i is not below the shard count $n" >&2; exit 2; }
mkdir -p "$out/parts"
srun --ntasks=1 "${CLOUDREF:-cloudref}" --threads "${SLURM_CPUS_PER_TASK:-1}" precompute \
    --grid "$grid" --seed "${SEED:-1}" \
    --shard "$i/$n" \
    -o "$out/parts/transport.ctt.shard-$i-of-$n" \
    --checkpoint-every-s "${CHECKPOINT_EVERY_S:-30}" \
    --resume --json
