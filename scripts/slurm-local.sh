#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the cluster tests and benchmarks: Debian 12's
# slurm-wlm (22.05) and munge, slurmctld and slurmd on localhost, proctrack/linuxproc, no cgroups,
# every daemon as root. Usage: scripts/slurm-local.sh start|stop|status
# State lives under ${LSPROJ_SLURM_DIR:-/tmp/lsproj-slurm}; `stop` kills the daemons and removes it.
set -euo pipefail
cd "$(dirname "$0")/.."
state=${LSPROJ_SLURM_DIR:-/tmp/lsproj-slurm}
conf=$state/slurm.conf

start() {
  scripts/install-packages.sh slurm-wlm munge
  mkdir -p "$state"/{ctld,slurmd,log,munge}
  # munge: a fresh key and its own socket, so a host's own munge is left alone.
  if [ ! -f "$state/munge/munge.key" ]; then
    dd if=/dev/urandom of="$state/munge/munge.key" bs=1024 count=1 status=none
    chmod 600 "$state/munge/munge.key"
  fi
  pkill -f "munged.*$state" 2>/dev/null || true
  munged --force --key-file="$state/munge/munge.key" --socket="$state/munge/munge.socket" \
    --pid-file="$state/munge/munged.pid" --log-file="$state/log/munged.log" --seed-file="$state/munge/seed"
  local host cpus mem
  host=$(hostname -s)
  cpus=$(nproc)
  mem=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 * 9 / 10))
  cat > "$conf" <<CONF
ClusterName=lsproj-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$state/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/slurmd
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
InactiveLimit=0
KillWait=5
MinJobAge=300
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
CONF
  export SLURM_CONF=$conf
  slurmctld -f "$conf"
  slurmd -f "$conf"
  for _ in $(seq 60); do
    if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
      echo "slurm-local: up (SLURM_CONF=$conf)"
      return 0
    fi
    sleep 1
  done
  echo "slurm-local: the node did not come up; logs in $state/log" >&2
  tail -20 "$state"/log/*.log >&2 || true
  return 1
}

stop() {
  for pid in "$state/slurmd.pid" "$state/slurmctld.pid" "$state/munge/munged.pid"; do
    [ -f "$pid" ] && kill "$(cat "$pid")" 2>/dev/null || true
  done
  sleep 1
  rm -rf "$state"
  echo "slurm-local: stopped"
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  status) SLURM_CONF=$conf sinfo ;;
  *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
