#!/usr/bin/env bash
# A real Slurm on this machine (issue 34): munged, slurmctld and slurmd of Debian's packages, started with
# a private configuration (a localhost node with this machine's CPUs, its own ports, state and sockets in
# the test's folder) and stopped at the end. `clearview sweep --slurm 4 --submit` submits a 4-shard family of
# 12 cases and its merge job; the test waits for the merge and checks the merged report against the same
# family run in one process. Exit 77 (counted as skipped by ctest) only when the daemons cannot start.
# usage: slurm_sweep.sh CLEARVIEW DATA OUT
set -euo pipefail
clearview=$1 data=$2 out=$3
rm -rf "$out"
mkdir -p "$out"/{state,spool,log}
out=$(cd "$out" && pwd)

skip() {
  echo "SKIPPED: $*"
  for f in "$out"/log/*.log; do [ -s "$f" ] && { echo "--- $f"; tail -20 "$f"; }; done
  exit 77
}
for tool in munged slurmctld slurmd sbatch sinfo scontrol; do
  command -v "$tool" >/dev/null || skip "$tool is not installed (setup.sh installs munge and slurm-wlm)"
done

cleanup() {
  [ -f "$out/slurm.conf" ] && SLURM_CONF="$out/slurm.conf" scontrol shutdown >/dev/null 2>&1 || true
  for pid_file in "$out"/slurmd.pid "$out"/slurmctld.pid "$out"/munged.pid; do
    [ -f "$pid_file" ] && kill "$(cat "$pid_file")" 2>/dev/null || true
  done
}
trap cleanup EXIT

# munge: a fresh key and its own socket.
head -c 1024 /dev/urandom >"$out/munge.key"
chmod 600 "$out/munge.key"
munged --key-file="$out/munge.key" --socket="$out/munge.sock" --pid-file="$out/munged.pid" \
  --log-file="$out/log/munged.log" --seed-file="$out/munge.seed" --force ||
  skip "munged did not start"

# Ports away from a system Slurm's 6817/6818 and from a concurrent run of this test.
port=$((20000 + ($$ % 10000) * 2))
host=$(hostname -s)
user=$(id -un)
cat >"$out/slurm.conf" <<EOF
ClusterName=clearview-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$out/munge.sock
CredType=cred/munge
StateSaveLocation=$out/state
SlurmdSpoolDir=$out/spool
SlurmctldPidFile=$out/slurmctld.pid
SlurmdPidFile=$out/slurmd.pid
SlurmctldLogFile=$out/log/slurmctld.log
SlurmdLogFile=$out/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$out/slurm.conf
slurmctld -f "$SLURM_CONF" || skip "slurmctld did not start"
slurmd -f "$SLURM_CONF" || skip "slurmd did not start"
for _ in $(seq 100); do
  sinfo -h -o %t 2>/dev/null | grep -q idle && break
  sleep 0.2
done
sinfo -h -o %t 2>/dev/null | grep -q idle || skip "the node did not come up: $(sinfo 2>&1 | tail -1)"

family=(--scenario "$data/scenarios/reach-behind-occluder.ini" --scenario "$data/scenarios/moving-occluder.ini"
  --samples 12 --modes qp-fsm,qp-no-occlusion --set duration=14
  --vary occluder.position.x+=-0.01:0.01 --vary vision.noise_px=0:1)

# Submitted from another folder: the scripts run where they were written from (#SBATCH --chdir).
ids=$(cd / && "$clearview" sweep "${family[@]}" --slurm 4 --submit --out "$out/job")
read -r array_id merge_id <<<"$ids"
echo "array job $array_id, merge job $merge_id"

# The merge job ends when every shard has succeeded and it has joined them (a minute at most here).
for _ in $(seq 300); do
  state=$(scontrol show job "$merge_id" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
  case "$state" in COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY) break ;; esac
  sleep 0.3
done
if [ "$state" != COMPLETED ]; then
  echo "FAILED: the merge job is $state"
  scontrol show job "$array_id" | grep -E "JobState|ExitCode" || true
  for f in "$out"/job/logs/*.log; do echo "--- $f"; cat "$f"; done
  exit 1
fi
for k in 0 1 2 3; do
  grep -q '"k": '"$k" "$out/job/shard-$k/shard.json" || { echo "FAILED: shard-$k is not shard $k/4"; exit 1; }
done

# The same family in one process: the merged report is its report, wall times aside.
"$clearview" sweep "${family[@]}" --quiet --out "$out/single" >/dev/null
strip() { sed -E 's/,[^,]*,"clearview sim/,"clearview sim/' "$1"; }
if ! diff <(strip "$out/single/sweep.csv") <(strip "$out/job/sweep.csv") >"$out/csv.diff"; then
  echo "FAILED: the merged sweep.csv differs from the single run's"
  head -20 "$out/csv.diff"
  exit 1
fi
cmp -s "$out/single/sweep.json" "$out/job/sweep.json" || { echo "FAILED: sweep.json differs"; exit 1; }
[ -s "$out/job/success.png" ] || { echo "FAILED: no success.png"; exit 1; }
echo "Slurm: 4 shards of 12 cases merged into the single run's report ($(grep -c . "$out/job/sweep.csv") lines)"
