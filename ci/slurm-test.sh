#!/usr/bin/env bash
# End-to-end test of `wallfollow sweep --slurm` on a real single-node Slurm cluster
# (recipe: the workplace's guide/slurm.md, copied below). Starts munged, slurmctld
# and slurmd on 127.0.0.1 with non-default ports under a temporary directory,
# submits a small sweep as a job array plus its dependent merge job, waits for them,
# and checks that the merged results.csv equals, byte for byte, the same sweep run
# locally. The daemons are stopped (by their pid files) and the directory removed
# however the script ends.
#
#   ci/slurm-test.sh              # builds target/debug/wallfollow first
#   WALLFOLLOW=path/to/wallfollow ci/slurm-test.sh
#
# Needs root (the daemons run as root, as in the recipe) and Debian's slurmctld,
# slurmd, slurm-client and munge packages, which it installs with apt-get if missing.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

say() { echo "slurm-test: $*"; }

if [ "$(id -u)" -ne 0 ]; then
  say "needs root (munged, slurmctld and slurmd run as root)" >&2
  exit 1
fi
if ! command -v sbatch >/dev/null || ! command -v slurmctld >/dev/null \
  || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  say "installing Slurm and munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq || true
  apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null
fi

if [ -z "${WALLFOLLOW:-}" ]; then
  cargo build -q -p wallfollow
  WALLFOLLOW="$ROOT/target/debug/wallfollow"
fi

BASE=$(mktemp -d /tmp/wallfollow-slurm.XXXXXX)
mkdir -p "$BASE"/{etc,munge,state,spool,log,run,work}
chmod 755 "$BASE/munge"

stop() {
  local pidfile=$1 pid
  [ -f "$pidfile" ] || return 0
  pid=$(cat "$pidfile" 2>/dev/null || true)
  [ -n "$pid" ] || return 0
  kill "$pid" 2>/dev/null || return 0
  for _ in $(seq 100); do
    kill -0 "$pid" 2>/dev/null || return 0
    sleep 0.1
  done
  kill -9 "$pid" 2>/dev/null || true
}

cleanup() {
  local rc=$?
  stop "$BASE/run/slurmd.pid"
  stop "$BASE/run/slurmctld.pid"
  stop "$BASE/run/munged.pid"
  if [ "$rc" -ne 0 ]; then
    for f in "$BASE"/log/*.log "$BASE"/work/cluster/slurm/*.log; do
      [ -f "$f" ] || continue
      echo "---- $f (last lines)"
      tail -n 20 "$f"
    done
    say "FAILED"
  fi
  rm -rf "$BASE"
  exit "$rc"
}
trap cleanup EXIT

# munge: the authentication daemon, with a fresh key and its own socket
dd if=/dev/urandom of="$BASE/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$BASE/munge/munge.key"
munged --force --key-file="$BASE/munge/munge.key" --socket="$BASE/munge/munge.socket" \
  --pid-file="$BASE/run/munged.pid" --log-file="$BASE/log/munged.log" --seed-file="$BASE/munge/munged.seed"

H=$(hostname -s)
CPUS=$(nproc)
MEM=$(($(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) - 512))
cat >"$BASE/etc/slurm.conf" <<EOF
ClusterName=ci
SlurmctldHost=$H(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$BASE/munge/munge.socket
StateSaveLocation=$BASE/state
SlurmdSpoolDir=$BASE/spool
SlurmctldPidFile=$BASE/run/slurmctld.pid
SlurmdPidFile=$BASE/run/slurmd.pid
SlurmctldLogFile=$BASE/log/slurmctld.log
SlurmdLogFile=$BASE/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
NodeName=$H NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$BASE/etc/slurm.conf"
slurmctld -f "$SLURM_CONF" -i
slurmd -f "$SLURM_CONF"

for i in $(seq 300); do
  state=$(sinfo -h -N -o %t 2>/dev/null || true)
  [ "$state" = "idle" ] && break
  if [ "$i" -eq 300 ]; then
    say "node never became idle (state: ${state:-none})" >&2
    exit 1
  fi
  sleep 0.1
done
say "cluster up: node $H, $CPUS CPUs"

# the sweep: paper Fig. 5 shortened to 5 s, 2 x 2 grid x 2 seeds = 8 runs, 3 shards
W="$BASE/work"
cat >"$W/spec.toml" <<EOF
base = "$ROOT/scenarios/paper-fig5.toml"
seeds = [1, 2]
[set]
"experiment.duration_s" = 5.0
[grid]
"robots.follower.track.mirror_filter" = ["none", "farther"]
"media.rab.reflections" = [true, false]
EOF

"$WALLFOLLOW" sweep "$W/spec.toml" --out "$W/local" --jobs 2 >/dev/null
submitted=$("$WALLFOLLOW" sweep "$W/spec.toml" --slurm --array-size 3 --submit --out "$W/cluster")
echo "$submitted"
array=$(echo "$submitted" | sed -n 's/^submitted array job \([0-9]*\) and merge job \([0-9]*\).*/\1/p')
merge=$(echo "$submitted" | sed -n 's/^submitted array job \([0-9]*\) and merge job \([0-9]*\).*/\2/p')
if [ -z "$array" ] || [ -z "$merge" ]; then
  say "no job ids in the output of --submit" >&2
  exit 1
fi

for i in $(seq 1200); do
  left=$(squeue -h -j "$array,$merge" -o %i 2>/dev/null | wc -l)
  [ "$left" -eq 0 ] && break
  if [ "$i" -eq 1200 ]; then
    say "jobs still queued after 120 s:" >&2
    squeue -j "$array,$merge" >&2 || true
    exit 1
  fi
  sleep 0.1
done

merge_state=$(scontrol show job "$merge" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -n 1)
if [ "$merge_state" != "COMPLETED" ]; then
  say "merge job $merge ended as ${merge_state:-unknown}" >&2
  exit 1
fi
for k in 0 1 2; do
  [ -f "$W/cluster/shard-$k/results.csv" ] || { say "shard $k wrote no results.csv" >&2; exit 1; }
done
if ! cmp "$W/local/results.csv" "$W/cluster/results.csv"; then
  diff "$W/local/results.csv" "$W/cluster/results.csv" | head -n 20 >&2 || true
  say "merged results.csv differs from the local sweep" >&2
  exit 1
fi
rows=$(($(wc -l <"$W/cluster/results.csv") - 1))
say "ok: array job $array (3 tasks) and merge job $merge; merged results.csv ($rows runs) equals the local sweep byte for byte"
