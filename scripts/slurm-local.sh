#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for testing `nanou cv --plan --format slurm`:
#   scripts/slurm-local.sh start [DIR]   installs Debian's Slurm and MUNGE if missing, writes
#                                        DIR/slurm.conf for this host, starts munged, slurmctld
#                                        and slurmd, and waits until the node takes jobs
#   scripts/slurm-local.sh stop [DIR]    stops the daemons that `start` started
# DIR defaults to /tmp/nanou-slurm. Every Slurm command must then see SLURM_CONF=DIR/slurm.conf
# (`start` prints the export line); the machine's /etc/slurm is never written.
#
# Why this configuration: CI containers have no systemd and no delegated cgroups, so processes
# are tracked by parent pid (proctrack/linuxproc) and tasks are not confined (task/none); the
# daemons run as root, so one user owns state, spool and jobs. There is no slurmdbd (a MariaDB
# server, minutes to set up), so sacct has no records; finished jobs stay in slurmctld for an
# hour (MinJobAge), where `scontrol show job` reads their final state.
set -euo pipefail
action=${1:?usage: slurm-local.sh start|stop [DIR]}
dir=$(realpath -m "${2:-/tmp/nanou-slurm}")
conf="$dir/slurm.conf"

install_packages() {
    command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v sbatch >/dev/null \
        && command -v munged >/dev/null && return
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        slurmctld slurmd slurm-client munge >/dev/null
}

# MUNGE authenticates every Slurm message; the package makes a key on install, a bare image may not.
start_munge() {
    if [[ ! -s /etc/munge/munge.key ]]; then
        mungekey --create --keyfile=/etc/munge/munge.key
        chown munge:munge /etc/munge/munge.key
        chmod 0400 /etc/munge/munge.key
    fi
    if munge -n </dev/null >/dev/null 2>&1; then
        return # a munged is already serving this machine
    fi
    install -d -o munge -g munge -m 0755 /run/munge
    runuser -u munge -- /usr/sbin/munged
    touch "$dir/started-munged"
}

write_conf() {
    local host node
    host=$(hostname -s)
    # `slurmd -C` prints this host's NodeName, CPUs, sockets, cores and RealMemory as Slurm sees them.
    node=$(slurmd -C | head -n1)
    mkdir -p "$dir/state" "$dir/spool"
    cat >"$conf.tmp" <<CONF
ClusterName=nanou-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
MpiDefault=none
ReturnToService=2
MinJobAge=3600
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=local Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
    mv "$conf.tmp" "$conf"
}

running() { [[ -s "$1" ]] && kill -0 "$(cat "$1")" 2>/dev/null; }

start() {
    mkdir -p "$dir"
    install_packages
    start_munge
    write_conf
    export SLURM_CONF="$conf"
    running "$dir/slurmctld.pid" || slurmctld -f "$conf"
    running "$dir/slurmd.pid" || slurmd -f "$conf"
    local i
    for i in $(seq 60); do
        if [[ "$(sinfo -h -o %T 2>/dev/null)" == idle* ]]; then
            echo "export SLURM_CONF=$conf"
            return
        fi
        sleep 1
    done
    echo "slurm-local: the node did not become idle in 60 s; logs: $dir/slurmctld.log $dir/slurmd.log" >&2
    sinfo -N -l >&2 || true
    return 1
}

stop() {
    local name
    for name in slurmd slurmctld; do
        if running "$dir/$name.pid"; then
            kill "$(cat "$dir/$name.pid")"
        fi
    done
    if [[ -f "$dir/started-munged" ]] && running /run/munge/munged.pid; then
        kill "$(cat /run/munge/munged.pid)"
        rm -f "$dir/started-munged"
    fi
}

case "$action" in
    start) start ;;
    stop) stop ;;
    *) echo "usage: slurm-local.sh start|stop [DIR]" >&2; exit 2 ;;
esac
