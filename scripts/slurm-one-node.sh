#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the tests of `orchestrator experiment --slurm`
# (tests/tests/slurm.rs) and for trying it out: `start` brings up munge, slurmctld and slurmd
# (Debian's slurm-wlm and munge; the configuration verified on these machines is in
# ../shared/SLURM_NOTES.md), `stop` shuts down what `start` started, `status` prints sinfo.
# Needs root. It writes /etc/slurm/slurm.conf only where there is none or where it wrote it
# before (the file's first line says so): an existing cluster's configuration is never touched.
set -euo pipefail
STATE=/run/lfc-slurm
CONF=/etc/slurm/slurm.conf
MARK="# written by lfc-lattice scripts/slurm-one-node.sh"

need() { command -v "$1" >/dev/null || { echo "slurm-one-node: $1 not found (apt-get install slurm-wlm munge)" >&2; exit 2; }; }

start() {
  need munged; need slurmctld; need slurmd; need sinfo
  [ "$(id -u)" = 0 ] || { echo "slurm-one-node: start needs root" >&2; exit 2; }
  mkdir -p "$STATE"
  if [ -f "$CONF" ] && ! head -1 "$CONF" | grep -qF "$MARK"; then
    echo "slurm-one-node: $CONF belongs to another cluster; not touching it" >&2; exit 2
  fi
  # munge: a key, its folders, the daemon.
  getent passwd munge >/dev/null || { echo "slurm-one-node: no user munge (is the munge package installed?)" >&2; exit 2; }
  mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
  if [ ! -s /etc/munge/munge.key ]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
  fi
  chown munge: /etc/munge /run/munge /var/lib/munge /var/log/munge /etc/munge/munge.key
  chmod 400 /etc/munge/munge.key
  if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    runuser -u munge -- /usr/sbin/munged
    touch "$STATE/started-munged"
    for _ in $(seq 50); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
  fi
  if sinfo -h >/dev/null 2>&1; then
    echo "slurm-one-node: a cluster is up already"; sinfo; return 0
  fi
  local host cpus
  host=$(hostname -s); cpus=$(nproc)
  mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
  cat > "$CONF" <<CONF
$MARK
ClusterName=lfc
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
NodeName=$host CPUs=$cpus RealMemory=20000 State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  slurmctld
  slurmd
  for _ in $(seq 100); do
    if sinfo -h -o %T 2>/dev/null | grep -q idle; then
      echo "slurm-one-node: up"; sinfo; return 0
    fi
    sleep 0.2
  done
  echo "slurm-one-node: the node is not idle after 20 s; see /var/log/slurm/" >&2
  sinfo >&2 || true
  exit 1
}

stop_pid() { # stop the daemon whose pid is in file $1
  [ -f "$1" ] || return 0
  local pid; pid=$(cat "$1")
  kill "$pid" 2>/dev/null || true
  for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -9 "$pid" 2>/dev/null || true
  rm -f "$1"
}

stop() {
  if [ -f "$CONF" ] && head -1 "$CONF" | grep -qF "$MARK"; then
    scontrol shutdown >/dev/null 2>&1 || true
    stop_pid "$STATE/slurmd.pid"
    stop_pid "$STATE/slurmctld.pid"
  fi
  if [ -f "$STATE/started-munged" ]; then
    stop_pid /run/munge/munged.pid
    rm -f "$STATE/started-munged"
  fi
  echo "slurm-one-node: stopped"
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  status) sinfo ;;
  *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
