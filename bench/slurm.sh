#!/usr/bin/env bash
# A real Slurm run of tetstream on this one machine (docs/cluster.md):
#   bash bench/slurm.sh            # as root on a fresh Debian 12 machine
# Installs slurm-wlm and munge if missing, builds tetstream (Release),
# starts munged, slurmctld and slurmd with a one-node slurm.conf under
# /tmp/tetstream-slurm, then:
#   1. an array job of 4 tasks (bench/slurm/refine_array.sbatch), shard I/4
#      each, into one dataset;
#   2. task 1 requeued while it runs (Slurm sends it SIGTERM, as at a
#      preemption or a time limit, and queues it again): it resumes;
#   3. the dependent step (bench/slurm/check.sbatch, afterok): info, verify
#      against the input, export to .pvtu;
#   4. the dataset's digest against a single process's run of the same job.
# Stops the daemons it started on exit. Prints what Slurm and tetstream said.
# TETSTREAM_BIN=DIR uses the tetstream in DIR instead of building one.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
[ "$(id -u)" = 0 ] || { echo "slurm.sh: run as root (it starts Slurm's daemons)" >&2; exit 2; }

missing=()
for p in slurm-wlm munge cmake ninja-build g++ catch2 libcli11-dev libtbb-dev libxxhash-dev nlohmann-json3-dev \
  libopenvdb-dev libboost-iostreams-dev zlib1g-dev pkg-config; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
# TETSTREAM_BIN: a directory holding a tetstream already built, instead.
bin=${TETSTREAM_BIN:-$root/build/release/stream}
if [ -z "${TETSTREAM_BIN:-}" ]; then
  cmake --preset release >/dev/null
  cmake --build --preset release -j "$(nproc)" --target tetstream >/dev/null
fi
export PATH="$bin:$PATH"

work=/tmp/tetstream-slurm
rm -rf "$work"
mkdir -p "$work"/{state,spool,jobs}
host=$(hostname -s)
cpus=$(nproc)
memory=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2))
cat >"$work/slurm.conf" <<CONF
ClusterName=tetstream
SlurmctldHost=$host(127.0.0.1)
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmUser=root
ReturnToService=2
KillWait=30
JobRequeue=1
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"

if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
  chown munge:munge /etc/munge/munge.key
  chmod 400 /etc/munge/munge.key
fi
mkdir -p /run/munge && chown munge:munge /run/munge
pgrep -x munged >/dev/null || runuser -u munge -- /usr/sbin/munged
stop() {
  [ -s "$work/slurmd.pid" ] && kill "$(cat "$work/slurmd.pid")" 2>/dev/null || true
  [ -s "$work/slurmctld.pid" ] && kill "$(cat "$work/slurmctld.pid")" 2>/dev/null || true
}
trap stop EXIT
slurmctld -i
slurmd
for _ in $(seq 60); do sinfo -h -o %T 2>/dev/null | grep -qE "idle|mixed" && break; sleep 1; done
echo "== Slurm $(sinfo --version | cut -d' ' -f2): node $host, $cpus CPUs"
sinfo

cd "$work/jobs"
tetstream gen box --cells 20 -o box.tets --quiet
options="--min-length 0.0012"
echo "== a single process, for the digest to compare with"
tetstream refine box.tets -o single.tets $options --quiet
single=$(tetstream info single.tets | awk '/content digest/ {print $3}')
rm single.tets

echo "== the array job: 4 shards into one dataset"
array=$(sbatch --parsable --array=0-3 --export=ALL,INPUT=box.tets,DATASET=box_dataset,REFINE_OPTIONS="$options" \
  "$root/bench/slurm/refine_array.sbatch")
check=$(sbatch --parsable --dependency=afterok:"$array" --export=ALL,INPUT=box.tets,DATASET=box_dataset \
  "$root/bench/slurm/check.sbatch")
echo "submitted array job $array (tasks 0-3) and the check $check (afterok:$array)"

# Task 1 requeued while it runs: once its tetstream has started, a second
# later (a task runs for about two seconds here).
task1() {
  for p in $(pgrep -f "tetstream refine box.tets -o box_dataset" || true); do
    tr '\0' '\n' <"/proc/$p/environ" 2>/dev/null | grep -qx "SLURM_ARRAY_TASK_ID=1" && echo "$p"
  done
}
for _ in $(seq 1200); do
  [ -n "$(task1)" ] && break
  sleep 0.05
done
sleep 1
echo "== task 1 is $(squeue -h -j "${array}_1" -o %T), its tetstream $(task1) running, $(find box_dataset -name 'unit-*.tets' | wc -l) parts in the dataset: requeued (SIGTERM, then back in the queue)"
scontrol requeue "${array}_1"
# A requeued job waits two minutes before it may start again; here, not.
for _ in $(seq 300); do
  [ "$(squeue -h -j "${array}_1" -o %T 2>/dev/null)" = PENDING ] && break
  sleep 0.1
done
scontrol update JobId="${array}_1" StartTime=now

for _ in $(seq 1800); do
  [ -z "$(squeue -h -j "$array,$check" 2>/dev/null)" ] && break
  sleep 1
done
echo "== accounting"
for t in 0 1 2 3; do
  scontrol show job "${array}_$t" 2>/dev/null | grep -oE "JobState=[A-Z]+|Restarts=[0-9]+|ExitCode=[0-9:]+" | tr '\n' ' '
  echo " (task $t)"
done
for t in 0 1 2 3; do
  echo "== refine-${array}_$t.log"
  cat refine-"${array}"_"$t".log
done
echo "== check-$check.log"
cat check-"$check".log
dataset=$(tetstream info box_dataset | awk '/content digest/ {print $3}')
echo "== digest: dataset $dataset, single process $single"
[ "$dataset" = "$single" ] && echo "slurm.sh: OK" || { echo "slurm.sh: the digests differ" >&2; exit 1; }
