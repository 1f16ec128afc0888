# Single-node Slurm cluster for the tests (Debian 12 slurm-wlm + munge, as root, without
# systemd): the functions checked on the project's machines (../shared/docs/slurm-notes.md),
# unchanged. Source it, then: slurm_start; ...; slurm_stop (trap slurm_stop EXIT).
# source this (safe under set -euo pipefail); then: slurm_start; ...; slurm_stop
_slurm_alive() { local p; p=$(cat "$1" 2>/dev/null) && [ -n "$p" ] && [ "$(cat /proc/$p/comm 2>/dev/null)" = "$2" ]; }
_slurm_kill_pidfile() {   # PIDFILE NAME: TERM that pid (KILL after 10 s) only if it is NAME; wait for it
  local p i; p=$(cat "$1" 2>/dev/null) || p=
  if [ -n "$p" ] && [ "$(cat /proc/$p/comm 2>/dev/null)" = "$2" ]; then
    kill -TERM "$p" 2>/dev/null || true
    for i in $(seq 100); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$p" 2>/dev/null; then kill -KILL "$p" 2>/dev/null || true; fi
  fi
  rm -f "$1"
}
slurm_start() {
  local h c m i t0; t0=$(date +%s.%N); h=$(hostname -s); c=$(nproc)
  m=$(free -m | awk '/^Mem:/{print int($7*0.9)}')            # RealMemory = 90% of "available"
  { _slurm_alive /run/slurmctld.pid slurmctld || _slurm_alive /run/slurmd.pid slurmd ||
    _slurm_alive /run/munge/munged.pid munged; } && slurm_stop  # idempotent
  [ -s /etc/munge/munge.key ] || mungekey --create
  mkdir -p /run/munge /var/lib/munge /var/log/munge /var/log/slurm /etc/slurm
  chown munge:munge /etc/munge /etc/munge/munge.key /run/munge /var/lib/munge /var/log/munge
  chmod 0700 /etc/munge; chmod 0600 /etc/munge/munge.key; chmod 0755 /run/munge
  runuser -u munge -- /usr/sbin/munged || return 1            # daemonizes; /run/munge/munged.pid
  for i in $(seq 50); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
  munge -n | unmunge >/dev/null || { echo "munge broken" >&2; return 1; }
  rm -rf /var/spool/slurmctld /var/spool/slurmd; mkdir -p /var/spool/slurmctld /var/spool/slurmd
  cat > /etc/slurm/slurm.conf <<EOF
ClusterName=ci
SlurmctldHost=$h(127.0.0.1)
SlurmUser=root
SlurmdUser=root
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
DependencyParameters=kill_invalid_depend
SchedulerParameters=batch_sched_delay=0
EnforcePartLimits=ALL
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=/var/log/slurm/jobcomp.log
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
MinJobAge=86400
NodeName=$h NodeAddr=127.0.0.1 CPUs=$c RealMemory=$m State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  : > /var/log/slurm/slurmctld.log; : > /var/log/slurm/slurmd.log; : > /var/log/slurm/jobcomp.log
  slurmctld && slurmd || return 1                             # both daemonize, write pid files
  for i in $(seq 300); do [ "$(sinfo -h -n "$h" -o %T 2>/dev/null)" = idle ] && break; sleep 0.1; done
  [ "$(sinfo -h -n "$h" -o %T 2>/dev/null)" = idle ] ||
    { sinfo -R >&2; tail -n 20 /var/log/slurm/slurm*.log >&2; return 1; }
  awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN{printf "slurm up in %.2f s\n", b-a}'
}
slurm_stop() {
  local i
  if _slurm_alive /run/slurmctld.pid slurmctld; then   # client cmds block ~9 s each with no controller
    scancel --user=root 2>/dev/null || true
    for i in $(seq 300); do [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break; sleep 0.1; done
    scontrol shutdown >/dev/null 2>&1 || true           # stops slurmctld and slurmd
  fi
  _slurm_kill_pidfile /run/slurmctld.pid slurmctld
  _slurm_kill_pidfile /run/slurmd.pid slurmd
  _slurm_kill_pidfile /run/munge/munged.pid munged
}
slurm_wait() {  # ID[,ID...] [timeout_s]: until every job / array task is in a final state
  # Seen twice in a row, a second apart: right after an scancel of one array task, squeue can
  # list the array's records mid-change (a RUNNING task missing), which once let this return
  # while a task and the merge job depending on it were still to run.
  local tmo=${2:-3600} t0=$SECONDS out final=0
  while :; do
    if out=$(squeue -h -t all -r -j "$1" -o %T 2>/dev/null) && [[ -n $out ]] &&
       ! echo "$out" | grep -qvE '^(COMPLETED|FAILED|CANCELLED|TIMEOUT|OUT_OF_MEMORY|NODE_FAIL|BOOT_FAIL|DEADLINE|PREEMPTED)$'; then
      final=$((final + 1))
      ((final >= 2)) && return 0
    else
      final=0
    fi
    [ $((SECONDS - t0)) -ge "$tmo" ] && { echo "slurm_wait: timeout ($1)" >&2; return 124; }
    sleep 1
  done
}
slurm_task_status() {  # JOBID -> lines "<task|-> <JobState> <exit>:<signal>", no accounting needed
  scontrol -o show job "$1" | awk '{t="-";s="";e="";for(i=1;i<=NF;i++){split($i,kv,"=");if(kv[1]=="ArrayTaskId")t=kv[2]
    if(kv[1]=="JobState")s=kv[2];if(kv[1]=="ExitCode")e=kv[2]} print t,s,e}' | sort -n
}
