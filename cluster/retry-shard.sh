#!/usr/bin/env bash
# Reruns failed tasks of a cluster/submit-tables.sh submission and points its
# merge job at them. Prints the new job.
#
#   cluster/retry-shard.sh OUTDIR TASKS      (TASKS: 3, or 3,17,40-42)
#
# Each task resumes from its checkpoint (the part file it left), so it loses
# at most the cells of its last CHECKPOINT_EVERY_S seconds. The merge job,
# which afterok on a failed array never starts, then waits for the whole
# first array and earlier reruns to end (afterany) and for this rerun to
# succeed (afterok); if it is gone, a new one is submitted. Environment: as cluster/submit-tables.sh.
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 OUTDIR TASKS" >&2; exit 2; }
out=$(cd "$1" && pwd) tasks=$2
here=$(cd "$(dirname "$0")" && pwd)
[ -e "$out/jobs" ] || { echo "$0: $out/jobs not found: OUTDIR is not a submit-tables.sh output" >&2; exit 2; }
GRID= N= ARRAY= MERGE= RETRIES=
# shellcheck disable=SC1091
. "$out/jobs"
cpus=()
[ -n "${CPUS_PER_TASK:-}" ] && cpus=(--cpus-per-task="$CPUS_PER_TASK")
retry=$(sbatch --parsable --array="$tasks" "${cpus[@]}" \
    --output="$out/logs/shard-%a.%A.log" \
    "$here/precompute.sbatch" "$GRID" "$N" "$out")
retry=${retry%%;*}
# earlier reruns must have ended (their tasks may have been rerun again)
dep="afterany:$ARRAY${RETRIES:+:$RETRIES},afterok:$retry"
if ! scontrol update JobId="$MERGE" Dependency="$dep" 2>/dev/null; then
    MERGE=$(sbatch --parsable --dependency="$dep" \
        --output="$out/logs/merge.%j.log" \
        "$here/merge.sbatch" "$N" "$out")
    MERGE=${MERGE%%;*}
fi
printf 'GRID=%q\nN=%s\nARRAY=%s\nMERGE=%s\nRETRIES=%s\n' "$GRID" "$N" "$ARRAY" "$MERGE" \
    "${RETRIES:+$RETRIES:}$retry" >"$out/jobs"
echo "$retry"
