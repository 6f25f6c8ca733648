#!/usr/bin/env bash
# A single-node Slurm on this machine, for running seagrasp's sharded experiments as a real job
# array (slurm/run-array.sh). Installs Debian's slurm-wlm and munge if missing (needs root and
# apt), writes /etc/slurm/slurm.conf for this host (its name, CPU count and memory; one
# partition "local"; no accounting, no cgroups, so it also runs in containers), makes a munge
# key if there is none, and starts munged, slurmctld and slurmd unless they already run.
#
#   sudo slurm/start-local-slurm.sh          # start (idempotent)
#   sudo slurm/start-local-slurm.sh --stop   # stop the daemons this script started
#
# Logs: /var/log/slurm/slurmctld.log, /var/log/slurm/slurmd.log.
set -euo pipefail

conf_dir=/etc/slurm
state_dir=/var/lib/slurm/slurmctld
spool_dir=/var/spool/slurmd
log_dir=/var/log/slurm
run_dir=/run/slurm

if [[ ${1:-} == --stop ]]; then
    for pidfile in "$run_dir/slurmd.pid" "$run_dir/slurmctld.pid" /run/munge/munged.pid; do
        if [[ -s $pidfile ]] && kill -0 "$(cat "$pidfile")" 2>/dev/null; then
            kill "$(cat "$pidfile")"
            echo "stopped $(basename "$pidfile" .pid) (pid $(cat "$pidfile"))"
        fi
    done
    exit 0
fi

if [[ $(id -u) -ne 0 ]]; then
    echo "start-local-slurm.sh: run as root (it installs packages and starts daemons)" >&2
    exit 1
fi

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    echo "installing slurm-wlm and munge…"
    apt-get update -qq
    # Services are started below, not by the packages' scripts (there may be no init system).
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi

host=$(hostname -s)
cpus=$(nproc)
mem_mb=$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
mkdir -p "$conf_dir" "$state_dir" "$spool_dir" "$log_dir" "$run_dir"

cat >"$conf_dir/slurm.conf" <<CONF
# Written by seagrasp's slurm/start-local-slurm.sh: a single-node cluster on $host.
ClusterName=seagrasp-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
# One CPU per task: an array of N single-CPU tasks runs min(N, CPUs) at a time.
SelectTypeParameters=CR_CPU
StateSaveLocation=$state_dir
SlurmdSpoolDir=$spool_dir
SlurmctldPidFile=$run_dir/slurmctld.pid
SlurmdPidFile=$run_dir/slurmd.pid
SlurmctldLogFile=$log_dir/slurmctld.log
SlurmdLogFile=$log_dir/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MaxArraySize=10001
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF

# munge: a key, its run directory, the daemon (as the munge user).
if [[ ! -s /etc/munge/munge.key ]]; then
    if command -v mungekey >/dev/null; then
        mungekey --create --keyfile=/etc/munge/munge.key
    else
        dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
    fi
fi
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
mkdir -p /run/munge && chown munge:munge /run/munge && chmod 755 /run/munge
running() { [[ -s $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null; }
if ! running /run/munge/munged.pid; then
    runuser -u munge -- /usr/sbin/munged
fi
munge -n | unmunge >/dev/null

running "$run_dir/slurmctld.pid" || slurmctld
running "$run_dir/slurmd.pid" || slurmd
# Wait for the node to register, then make sure it takes jobs.
for _ in $(seq 30); do
    if sinfo -h -o %T 2>/dev/null | grep -Eq 'idle|mixed|allocated'; then
        break
    fi
    sleep 1
done
scontrol update NodeName="$host" State=RESUME 2>/dev/null || true
sinfo
