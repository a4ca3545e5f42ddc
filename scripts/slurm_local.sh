#!/usr/bin/env bash
# slurm_local.sh - run a throw-away single-node Slurm cluster on localhost.
#
#   slurm_local.sh start DIR   # create DIR, start munged + slurmctld + slurmd
#   slurm_local.sh stop DIR    # stop them by the pids recorded in DIR/pids
#
# Must run as root (SlurmUser=root, SlurmdUser=root).  Needs Debian's
# `slurm-wlm` (really only slurmctld, slurmd, slurm-client) and `munge`.
# No systemd needed: nothing under /etc, /run or /var is used, a system
# munged (Debian starts one on install when systemd is present) is left alone.
# Tested with Debian bookworm slurm-wlm 22.05.8 and munge 0.5.15.
#
# After `start`, clients need SLURM_CONF=DIR/slurm.conf in their environment
# (DIR/env holds `export SLURM_CONF=...`).  slurm.conf carries
# AuthInfo=socket=DIR/munge/munge.socket.2, so sbatch/squeue/scontrol reach
# our private munged through it.  Node name is "localhost", partition "debug".
#
# Environment knobs (all optional):
#   SLURM_LOCAL_CTLD_PORT    slurmctld port   (default 6817)
#   SLURM_LOCAL_SLURMD_PORT  slurmd port      (default 6818)
#   SLURM_LOCAL_TIMEOUT      seconds to wait for the node to be idle (default 60)
#   SLURM_LOCAL_EXTRA_CONF   extra lines appended to slurm.conf (later lines win)
set -euo pipefail

CTLD_PORT=${SLURM_LOCAL_CTLD_PORT:-6817}
SLURMD_PORT=${SLURM_LOCAL_SLURMD_PORT:-6818}
TIMEOUT=${SLURM_LOCAL_TIMEOUT:-60}
# NodeName.  slurmd is started with `-N localhost`, and SlurmctldHost is
# localhost, so the machine's hostname never needs to resolve.
NODE=localhost

die() { echo "slurm_local: $*" >&2; exit 1; }

show_logs() {
    local d=$1 f
    for f in "$d/munge/munged.log" "$d/log/slurmctld.log" "$d/log/slurmd.log" "$d"/log/*.stderr; do
        [ -s "$f" ] || continue
        echo "----- tail $f -----" >&2
        tail -n 25 "$f" >&2
    done
}

alive() { [ -n "${1:-}" ] && kill -0 "$1" 2>/dev/null; }

# wait_pidfile FILE SECONDS: wait for a daemon to write its pid file
wait_pidfile() {
    local f=$1 n=$(( $2 * 10 ))
    while [ $n -gt 0 ]; do
        if [ -s "$f" ] && alive "$(cat "$f")"; then return 0; fi
        sleep 0.1; n=$((n - 1))
    done
    return 1
}

# port_busy PORT: something accepts TCP connections on 127.0.0.1:PORT
port_busy() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }

cmd_start() {
    local d=$1 b p
    [ "$(id -u)" = 0 ] || die "must run as root"
    for b in munged mungekey slurmctld slurmd sinfo; do
        command -v "$b" >/dev/null || die "$b not found (apt-get install slurm-wlm munge)"
    done
    if [ -s "$d/pids" ]; then
        while read -r _ p; do
            alive "$p" && die "$d already has a running daemon (pid $p); run stop first"
        done < "$d/pids"
    fi
    for p in "$CTLD_PORT" "$SLURMD_PORT"; do
        port_busy "$p" && die "port $p is already in use (a system slurmctld/slurmd? another cluster?)"
    done
    mkdir -p "$d"
    d=$(cd "$d" && pwd)                       # absolute path, slurm.conf needs it
    case "$d" in *[[:space:]]*) die "DIR must not contain whitespace: '$d'";; esac
    # sockaddr_un.sun_path holds 108 bytes
    [ ${#d} -le 80 ] || die "DIR path too long for a unix socket: $d"
    # munged insists that every directory above its socket is world-executable
    # ("Socket is inaccessible: execute permissions for all required"); mktemp -d
    # and Rust's tempfile create 0700 directories, so open DIR up.
    chmod 0755 "$d"
    p=$d
    while [ "$p" != / ]; do
        [ $(( 0$(stat -c %a "$p") & 1 )) = 1 ] || die "$p is not world-executable; munged will refuse its socket"
        p=$(dirname "$p")
    done
    rm -rf "$d/munge" "$d/spool" "$d/state" "$d/log" "$d/run"   # never reuse old state
    mkdir -m 0755 "$d/munge" "$d/spool" "$d/state" "$d/log" "$d/run"
    : > "$d/pids"

    # ---- munge -----------------------------------------------------------
    # key: 0600 and owned by the user running munged (root here)
    mungekey --create --keyfile="$d/munge/munge.key"
    munged --key-file="$d/munge/munge.key" \
           --socket="$d/munge/munge.socket.2" \
           --pid-file="$d/munge/munged.pid" \
           --log-file="$d/munge/munged.log" \
           --seed-file="$d/munge/munged.seed" \
           </dev/null >/dev/null 2>>"$d/log/munged.stderr" \
        || { show_logs "$d"; die "munged failed to start"; }
    wait_pidfile "$d/munge/munged.pid" 10 || { show_logs "$d"; die "munged did not write its pid file"; }
    echo "munged $(cat "$d/munge/munged.pid")" >> "$d/pids"

    # ---- slurm.conf ------------------------------------------------------
    # slurmd -C prints e.g. "NodeName=vm CPUs=2 Boards=1 SocketsPerBoard=1
    # CoresPerSocket=2 ThreadsPerCore=1 RealMemory=24105".  RealMemory must be
    # set: it defaults to 1 MB and then every job (--mem or DefMemPerCPU) is
    # rejected with "Requested node configuration is not available".
    local hw topo mem
    hw=$(slurmd -C | head -n 1)
    topo=$(grep -o 'CPUs=[0-9]* Boards=[0-9]* SocketsPerBoard=[0-9]* CoresPerSocket=[0-9]* ThreadsPerCore=[0-9]*' <<<"$hw" || true)
    mem=$(sed -n 's/.* RealMemory=\([0-9]*\).*/\1/p' <<<"$hw")
    [ -n "$topo" ] && [ -n "$mem" ] || die "could not parse 'slurmd -C': $hw"
    mem=$(( mem * 95 / 100 ))   # head-room: a node reporting less than RealMemory is drained

    cat > "$d/slurm.conf" <<EOF
# written by slurm_local.sh
ClusterName=localtest
SlurmctldHost=localhost
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$d/munge/munge.socket.2
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/run/slurmctld.pid
SlurmdPidFile=$d/run/slurmd.pid
SlurmctldLogFile=$d/log/slurmctld.log
SlurmdLogFile=$d/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
# Without a default, a job without --mem is given ALL of the node's memory,
# so jobs run one at a time.
DefMemPerCPU=100
ReturnToService=2
# reject impossible requests (e.g. more CPUs than the node has) at submit
# time instead of leaving them pending forever (Reason=PartitionConfig)
EnforcePartLimits=ALL
MailProg=/bin/true
# finished jobs stay visible to squeue/scontrol for MinJobAge seconds
MinJobAge=300
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
Waittime=0
NodeName=$NODE NodeAddr=127.0.0.1 $topo RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
    [ -z "${SLURM_LOCAL_EXTRA_CONF:-}" ] || printf '%s\n' "$SLURM_LOCAL_EXTRA_CONF" >> "$d/slurm.conf"
    echo "export SLURM_CONF=$d/slurm.conf" > "$d/env"
    # also inherited by slurmd -> slurmstepd, which lets `stop` find strays
    export SLURM_CONF=$d/slurm.conf

    # ---- slurmctld / slurmd: they daemonise and write their pid files ------
    # stdio goes to files so a caller capturing our stdout does not hang
    slurmctld -f "$d/slurm.conf" </dev/null >>"$d/log/slurmctld.stderr" 2>&1 \
        || { show_logs "$d"; die "slurmctld failed to start"; }
    wait_pidfile "$d/run/slurmctld.pid" 20 || { show_logs "$d"; die "slurmctld did not start"; }
    echo "slurmctld $(cat "$d/run/slurmctld.pid")" >> "$d/pids"

    slurmd -f "$d/slurm.conf" -N "$NODE" </dev/null >>"$d/log/slurmd.stderr" 2>&1 \
        || { show_logs "$d"; die "slurmd failed to start"; }
    wait_pidfile "$d/run/slurmd.pid" 20 || { show_logs "$d"; die "slurmd did not start"; }
    echo "slurmd $(cat "$d/run/slurmd.pid")" >> "$d/pids"

    # ---- wait for the node to be idle --------------------------------------
    local n=$(( TIMEOUT * 2 )) state=
    while [ $n -gt 0 ]; do
        state=$(sinfo -h -N -n "$NODE" -o '%T' 2>/dev/null || true)
        [ "$state" = idle ] && break
        sleep 0.5; n=$((n - 1))
    done
    if [ "$state" != idle ]; then
        echo "slurm_local: node state '$state' after ${TIMEOUT}s" >&2
        scontrol show node "$NODE" >&2 || true
        show_logs "$d"
        die "node did not become idle (run '$0 stop $d' to clean up)"
    fi
    echo "slurm_local: cluster up in $d (SLURM_CONF=$d/slurm.conf)"
}

# stop_pids PID...: SIGTERM all, wait up to 15 s for all of them, then SIGKILL
stop_pids() {
    local p n=150 left
    for p in "$@"; do alive "$p" && kill -TERM "$p" 2>/dev/null || true; done
    while [ $n -gt 0 ]; do
        left=
        for p in "$@"; do alive "$p" && left="$left $p"; done
        [ -z "$left" ] && return 0
        sleep 0.1; n=$((n - 1))
    done
    echo "slurm_local: pids$left ignored SIGTERM, killing" >&2
    for p in $left; do kill -KILL "$p" 2>/dev/null || true; done
    sleep 0.2
}

# stray_steps CONF: slurmstepd processes started by the slurmd of this
# cluster (they inherit SLURM_CONF=CONF), plus all their descendants.
stray_steps() {
    local conf=$1 e p s ppid steps= all=
    for e in /proc/[0-9]*/environ; do
        p=${e#/proc/}; p=${p%/environ}
        [ "$(cat "/proc/$p/comm" 2>/dev/null)" = slurmstepd ] || continue
        tr '\0' '\n' < "$e" 2>/dev/null | grep -qxF "SLURM_CONF=$conf" && steps="$steps $p"
    done
    [ -n "$steps" ] || return 0
    all=$steps
    local changed=1
    while [ $changed = 1 ]; do       # transitive closure over parent pids
        changed=0
        for s in /proc/[0-9]*/stat; do
            p=${s#/proc/}; p=${p%/stat}
            case " $all " in *" $p "*) continue;; esac
            s=$(cat "$s" 2>/dev/null) || continue
            s=${s##*) }; ppid=$(set -- $s; echo "$2")
            case " $all " in *" $ppid "*) all="$all $p"; changed=1;; esac
        done
    done
    echo $all
}

cmd_stop() {
    local d=$1
    [ -d "$d" ] || { echo "slurm_local: nothing to stop in $d"; return 0; }
    d=$(cd "$d" && pwd)
    export SLURM_CONF=$d/slurm.conf
    local ctld ids
    ctld=$([ -f "$d/pids" ] && awk '$1=="slurmctld"{print $2}' "$d/pids" || true)
    # cancel whatever is still queued/running so no slurmstepd outlives slurmd
    if alive "$ctld"; then
        ids=$(timeout 10 squeue -h -o %i 2>/dev/null || true)
        if [ -n "$ids" ]; then
            timeout 10 scancel --full $ids 2>/dev/null || true
            local n=50
            while [ -n "$(timeout 10 squeue -h -t R,CG -o %i 2>/dev/null)" ] && [ $n -gt 0 ]; do
                sleep 0.2; n=$((n - 1))
            done
        fi
    fi
    # Each daemon takes 1-2 s to shut down; stop them all at once (none of
    # them needs the others while shutting down).  Only the recorded pids.
    [ -f "$d/pids" ] && stop_pids $(awk '{print $2}' "$d/pids")
    # safety net: job steps left behind (e.g. slurmctld had died already)
    local strays
    strays=$(stray_steps "$d/slurm.conf")
    if [ -n "$strays" ]; then
        echo "slurm_local: killing leftover job processes: $strays" >&2
        kill -KILL $strays 2>/dev/null || true
    fi
    rm -f "$d/pids"
    echo "slurm_local: stopped ($d)"
}

case "${1:-}" in
    start) [ $# -eq 2 ] || die "usage: $0 start DIR"; cmd_start "$2" ;;
    stop)  [ $# -eq 2 ] || die "usage: $0 stop DIR";  cmd_stop "$2" ;;
    *) echo "usage: $0 {start|stop} DIR" >&2; exit 2 ;;
esac
