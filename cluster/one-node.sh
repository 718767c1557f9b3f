#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for trying the job scripts of
# this folder (and for tests/cluster_slurm.rs, which runs them end to end).
#
#   cluster/one-node.sh start DIR [CTLD_PORT [SLURMD_PORT]]
#   cluster/one-node.sh stop DIR
#
# `start` runs munged, slurmctld and slurmd as root with everything under DIR
# (munge key and socket, slurm.conf, state, spool, logs, pid files): nothing in
# /etc, /run or /var is used, so it never collides with a site's Slurm or with
# another one-node cluster (give each its own DIR and ports; 6817 and 6818 by
# default). It returns once the node is idle and writes DIR/env; then
#   export SLURM_CONF=DIR/slurm.conf     (or: source DIR/env)
# points sbatch, squeue, scontrol and scancel at it.
# `stop` cancels its jobs, shuts the daemons down, stops munged and checks that
# none of them is left (it kills what is); it is safe to run on a half-started
# DIR and twice.
#
# Needs Debian's slurm-wlm and munge (apt-get install -y slurm-wlm munge).
set -euo pipefail

usage() {
    echo "usage: $0 start DIR [CTLD_PORT [SLURMD_PORT]] | $0 stop DIR" >&2
    exit 2
}
[ $# -ge 2 ] || usage
cmd=$1
[ "$cmd" = stop ] && [ ! -d "$2" ] && exit 0
mkdir -p "$2"
dir=$(cd "$2" && pwd)
conf=$dir/slurm.conf
# Every daemon of this cluster carries this variable in its environment: `stop`
# finds leftovers by it (slurmstepd included) without touching other clusters.
marker="CLOUDREF_ONE_NODE=$dir"

# Pids of the live (not zombie) processes that carry the marker, but $1.
ours() {
    local f p
    for f in $(grep -lsxzF "$marker" /proc/[0-9]*/environ); do
        p=${f#/proc/}
        p=${p%/environ}
        [ "$p" = "${1:-}" ] && continue
        # the state follows the parenthesised command name
        case $(sed 's/.*) //' "/proc/$p/stat" 2>/dev/null) in
        Z* | "") ;;
        *) echo "$p" ;;
        esac
    done
}

# Waits up to $1 seconds until no process of this cluster is left but $2.
wait_gone() {
    local end=$((SECONDS + $1))
    while [ -n "$(ours "${2:-}")" ]; do
        [ "$SECONDS" -lt "$end" ] || return 1
        sleep 0.1
    done
}

port_free() {
    # A listening port accepts the connection; a free one refuses it.
    ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null
}

start() {
    local ctld_port=${1:-6817} slurmd_port=${2:-6818} t
    for t in munged mungekey slurmctld slurmd sbatch squeue scontrol scancel sinfo; do
        command -v "$t" >/dev/null || {
            echo "$0: $t not found: install Slurm and munge (apt-get install -y slurm-wlm munge)" >&2
            exit 1
        }
    done
    [ "$(id -u)" = 0 ] || {
        echo "$0: run as root (slurmd starts the jobs as their users)" >&2
        exit 1
    }
    [ -z "$(ours)" ] || {
        echo "$0: a cluster is already running in $dir: run '$0 stop $dir' first" >&2
        exit 1
    }
    for t in "$ctld_port" "$slurmd_port"; do
        port_free "$t" || {
            echo "$0: port $t is in use (another cluster?): pass two free ports" >&2
            exit 1
        }
    done
    [ ${#dir} -le 80 ] || {
        echo "$0: $dir is too long for a socket path under it (at most 80 characters)" >&2
        exit 1
    }
    # munged wants every directory above its socket searchable by all
    chmod 755 "$dir"
    mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
    chmod 755 "$dir/munge"
    [ -e "$dir/munge/munge.key" ] || mungekey --create --keyfile="$dir/munge/munge.key"
    local node host
    host=$(hostname -s)
    # "NodeName=<host> CPUs=… Boards=… SocketsPerBoard=… CoresPerSocket=… ThreadsPerCore=… RealMemory=…"
    node=$(slurmd -C | head -n 1)
    cat >"$conf" <<EOF
ClusterName=cloudref-one-node
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.sock
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool/%n
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
KillWait=5
MinJobAge=600
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=main Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
    echo "export SLURM_CONF=$conf" >"$dir/env"
    export SLURM_CONF=$conf
    env "$marker" munged --socket="$dir/munge/munge.sock" --key-file="$dir/munge/munge.key" \
        --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" \
        --seed-file="$dir/munge/munged.seed"
    env "$marker" slurmctld -f "$conf"
    env "$marker" slurmd -f "$conf"
    t=$((SECONDS + 30))
    while [ "$SECONDS" -lt "$t" ]; do
        case $(sinfo -h -o %T 2>/dev/null) in
        idle) return 0 ;;
        esac
        sleep 0.1
    done
    echo "$0: the node did not come up in 30 s; logs in $dir/log" >&2
    sinfo >&2 || true
    tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
    exit 1
}

stop() {
    export SLURM_CONF=$conf
    local p
    if [ -e "$conf" ] && [ -n "$(ours)" ]; then
        # jobs first, so that no slurmstepd outlives slurmd
        scancel --full --quiet --user=root 2>/dev/null || true
        p=$((SECONDS + 15))
        while [ -n "$(squeue -h -o %i 2>/dev/null)" ] && [ "$SECONDS" -lt "$p" ]; do
            sleep 0.1
        done
        scontrol shutdown 2>/dev/null || true
        wait_gone 15 "$(cat "$dir/munge/munged.pid" 2>/dev/null)" || true
        # munged is the one left: it stops on a signal
        for p in $(ours); do kill "$p" 2>/dev/null || true; done
        wait_gone 5 || true
    fi
    p=$(ours)
    if [ -n "$p" ]; then
        echo "$0: killing what did not stop: $p" >&2
        # shellcheck disable=SC2086
        kill -9 $p 2>/dev/null || true
        wait_gone 5 || {
            echo "$0: processes of $dir still alive: $(ours)" >&2
            exit 1
        }
    fi
}

case $cmd in
start)
    shift 2
    start "$@"
    ;;
stop) stop ;;
*) usage ;;
esac
