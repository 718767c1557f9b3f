#!/bin/bash
# Joins the N parts of cluster/precompute.sbatch into OUTDIR/transport.ctt:
#   sbatch --dependency=afterok:<array job> cluster/merge.sbatch N OUTDIR
# `cloudref merge` fails, writing nothing, when a cell is in no part.
#SBATCH --job-name=cloudref-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=1:00:00

set -euo pipefail
[ $# -eq 2 ] || { echo "usage: sbatch $0 N OUTDIR" >&2; exit 2; }
n=$1 out=$2
parts=()
for ((i = 0; i < n; i++)); do
    parts+=("$out/parts/transport.ctt.shard-$i-of-$n")
done
srun --ntasks=1 "${CLOUDREF:-cloudref}" merge "${parts[@]}" -o "$out/transport.ctt"
