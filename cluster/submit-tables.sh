#!/usr/bin/env bash
# Submits a sharded transport table: an N-task array of precompute.sbatch and
# merge.sbatch as a job that starts once every task has succeeded
# (--dependency=afterok). Prints "<array job> <merge job>".
#
#   cluster/submit-tables.sh GRID N OUTDIR
#
# The table ends up in OUTDIR/transport.ctt, the parts in OUTDIR/parts, the
# logs in OUTDIR/logs (shard-<task>.<job>.log, merge.<job>.log); OUTDIR/jobs
# records the submission for cluster/retry-shard.sh. Environment:
# CPUS_PER_TASK (default: the scripts' 16), CLOUDREF, SEED, CHECKPOINT_EVERY_S
# (passed to the jobs), and Slurm's own SBATCH_* (partition, account, ...).
set -euo pipefail
[ $# -eq 3 ] || { echo "usage: $0 GRID N OUTDIR" >&2; exit 2; }
grid=$1 n=$2 out=$3
here=$(cd "$(dirname "$0")" && pwd)
[[ $n =~ ^[1-9][0-9]*$ ]] || { echo "$0: N must be a positive integer, got '$n'" >&2; exit 2; }
# a grid file is found from wherever the jobs run
[ -e "$grid" ] && grid=$(cd "$(dirname "$grid")" && pwd)/$(basename "$grid")
mkdir -p "$out/logs"
out=$(cd "$out" && pwd)
cpus=()
[ -n "${CPUS_PER_TASK:-}" ] && cpus=(--cpus-per-task="$CPUS_PER_TASK")
array=$(sbatch --parsable --array="0-$((n - 1))" "${cpus[@]}" \
    --output="$out/logs/shard-%a.%A.log" \
    "$here/precompute.sbatch" "$grid" "$n" "$out")
array=${array%%;*}
merge=$(sbatch --parsable --dependency="afterok:$array" \
    --output="$out/logs/merge.%j.log" \
    "$here/merge.sbatch" "$n" "$out")
merge=${merge%%;*}
printf 'GRID=%q\nN=%s\nARRAY=%s\nMERGE=%s\n' "$grid" "$n" "$array" "$merge" >"$out/jobs"
echo "$array $merge"
