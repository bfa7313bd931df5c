#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, for the campaign engine's test:
# this host as controller and node, its state and logs in a folder of its
# own. As root (munged and slurmd need it).
#
#   tests/slurm_cluster.sh start DIR   writes DIR/slurm.conf, starts munged (if
#                                      none runs), slurmctld and slurmd; waits
#                                      until the node is idle; prints
#                                      SLURM_CONF=DIR/slurm.conf
#   tests/slurm_cluster.sh stop DIR    stops what start started
set -euo pipefail
cmd="${1:-}"; dir="${2:-}"
[ -n "$cmd" ] && [ -n "$dir" ] || { echo "usage: $0 start|stop DIR" >&2; exit 2; }
if [ "$(id -u)" != 0 ]; then echo "slurm_cluster.sh: needs root (munged and slurmd run as root)" >&2; exit 3; fi
for b in munged slurmctld slurmd sbatch sinfo; do
  command -v "$b" >/dev/null || { echo "slurm_cluster.sh: $b not installed (Debian's slurm-wlm and munge; scripts/setup.sh installs them)" >&2; exit 3; }
done
case "$cmd" in
  start)
    mkdir -p "$dir/state" "$dir/spool" "$dir/log" "$dir/munge"
    dir="$(cd "$dir" && pwd)"
    host="$(hostname -s)"
    cpus="$(nproc)"
    mem_mb="$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)"
    # ports of their own, clear of a cluster that may run here
    cat > "$dir/slurm.conf" <<CONF
ClusterName=octsuture-test
SlurmctldHost=$host
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    # (a munged that answers is used as it is; pgrep would also see the
    # zombies of earlier ones where nothing reaps them)
    if ! munge -n >/dev/null 2>&1; then
      mkdir -p /run/munge && chown munge:munge /run/munge 2>/dev/null || true
      if [ ! -s /etc/munge/munge.key ]; then
        (command -v mungekey >/dev/null && mungekey --create) || create-munge-key
      fi
      su -s /bin/sh munge -c "munged" 2>/dev/null || munged --force
      touch "$dir/started_munged"
    fi
    live_munged() { ps -o pid=,stat= -C munged | awk '$2 !~ /Z/ {print $1; exit}'; }
    # (the daemons cannot register until munged answers)
    for i in $(seq 1 40); do
      if munge -n >/dev/null 2>&1; then
        [ -f "$dir/started_munged" ] && live_munged > "$dir/munged.pid"
        break
      fi
      [ "$i" = 40 ] && { echo "slurm_cluster.sh: munged does not answer after 10 s" >&2; exit 1; }
      sleep 0.25
    done
    SLURM_CONF="$dir/slurm.conf" slurmctld -f "$dir/slurm.conf"
    SLURM_CONF="$dir/slurm.conf" slurmd -f "$dir/slurm.conf"
    for i in $(seq 1 60); do
      state="$(SLURM_CONF="$dir/slurm.conf" sinfo -h -N -o %t 2>/dev/null | head -1 || true)"
      [ "$state" = idle ] && { echo "SLURM_CONF=$dir/slurm.conf"; exit 0; }
      sleep 0.5
    done
    echo "slurm_cluster.sh: the node did not become idle in 30 s (state: ${state:-none}; see $dir/log)" >&2
    exit 1
    ;;
  stop)
    dir="$(cd "$dir" && pwd)"
    pids=""
    for p in slurmd slurmctld; do
      if [ -f "$dir/$p.pid" ]; then
        pid="$(cat "$dir/$p.pid")"
        kill "$pid" 2>/dev/null && pids="$pids $pid"
      fi
    done
    if [ -f "$dir/munged.pid" ]; then
      pid="$(cat "$dir/munged.pid")"
      [ -n "$pid" ] && kill "$pid" 2>/dev/null && pids="$pids $pid"
    fi
    # (they exit a moment after the signal; what is left after 5 s is killed)
    for i in $(seq 1 20); do
      alive=""
      for pid in $pids; do [ -d "/proc/$pid" ] && ! grep -q '^State:.*Z' "/proc/$pid/status" 2>/dev/null && alive="$alive $pid"; done
      [ -z "$alive" ] && exit 0
      sleep 0.25
    done
    kill -9 $alive 2>/dev/null || true
    exit 0
    ;;
  *) echo "usage: $0 start|stop DIR" >&2; exit 2 ;;
esac
