#!/usr/bin/env bash
# Cluster-job figures of docs/benchmarks.md ("Datasets, shards and MPI"):
#   bash bench/cluster.sh [BIN_DIR]      # BIN_DIR: tetstream and tetstream-mpi (default build/release/stream)
#   1. balance: the sphere workload (gen box --cells 20, the built-in
#      sphere, --min-length 0.005) in 4 and 7 shards: each shard's leaves,
#      the largest over the mean; beside it, 2 shards by chunk range;
#   2. the whole command, wall time with start-up, median of 3 alternated
#      runs: one process into a file, one into a dataset, mpirun -np 1 and
#      -np 2 (Open MPI binds each rank to a core: one thread each), and
#      --bind-to none -np 1 (one rank, every core);
#   3. the cost of a work unit: a job with almost no work (--min-length 1)
#      cut into 15 and into 1,500 units, one process and 2 ranks.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$(realpath "${1:-build/release/stream}")
t="$bin/tetstream"
mpi="$bin/tetstream-mpi"
mpirun=(mpirun --oversubscribe)
[ "$(id -u)" = 0 ] && mpirun+=(--allow-run-as-root)
work=$(mktemp -d /tmp/tetstream-cluster.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work"

seconds() { local s e; s=$(date +%s%N); "$@" >/dev/null 2>&1; e=$(date +%s%N); awk -v d=$((e - s)) 'BEGIN { printf "%.3f", d / 1e9 }'; }
median() { printf '%s\n' "$@" | sort -g | sed -n "$((($# + 1) / 2))p"; }
leaves_of() { /usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['dataset']['shard_leaves'])" "$1"; }

echo "== 1. balance: the sphere workload"
"$t" gen box --cells 20 -o box.tets --quiet
for n in 4 7; do
  rm -rf b
  counts=()
  for ((i = 0; i < n; i++)); do
    "$t" refine box.tets -o b --shard "$i/$n" --quiet --report r.json >/dev/null
    counts+=("$(leaves_of r.json)")
  done
  /usr/bin/python3 -c "
import sys; c=[int(x) for x in sys.argv[2:]]; m=sum(c)/len(c)
print(f'N = {sys.argv[1]}: leaves per shard {c}, largest / mean = {max(c)/m:.3f}')" "$n" "${counts[@]}"
done
chunks=$("$t" info box.tets | awk '/^  chunks/ {print $2}')
half=$((chunks / 2))
a=$("$t" refine box.tets -o c0.tets --chunks "0:$half" --quiet | awk 'NR==1 {print $2}')
b=$("$t" refine box.tets -o c1.tets --chunks "$half:$chunks" --quiet | awk 'NR==1 {print $2}')
echo "by chunk range (2 shards of the $chunks chunks): $a and $b leaves"

echo "== 2. the whole command: box --cells 20, --min-length 0.002"
opts=(--min-length 0.002 --quiet)
one=() ds=() m0=() m1=() m2=()
for r in 1 2 3; do
  rm -rf one.tets d m0 m1 m2
  one+=("$(seconds "$t" refine box.tets -o one.tets "${opts[@]}")")
  ds+=("$(seconds "$t" refine box.tets -o d "${opts[@]}")")
  m0+=("$(seconds "${mpirun[@]}" -np 1 "$mpi" refine box.tets -o m0 "${opts[@]}")")
  m1+=("$(seconds "${mpirun[@]}" --bind-to none -np 1 "$mpi" refine box.tets -o m1 "${opts[@]}")")
  m2+=("$(seconds "${mpirun[@]}" -np 2 "$mpi" refine box.tets -o m2 "${opts[@]}")")
done
"$t" info one.tets | grep -E "tetrahedra|content digest"
for d in d m0 m1 m2; do echo "$d: $("$t" info $d | grep 'content digest')"; done
echo "one process, one file:     median $(median "${one[@]}") s  (${one[*]})"
echo "one process, a dataset:    median $(median "${ds[@]}") s  (${ds[*]})"
echo "mpirun -np 1 (bound to a core, a thread):  median $(median "${m0[@]}") s  (${m0[*]})"
echo "mpirun --bind-to none -np 1 (2 threads): median $(median "${m1[@]}") s  (${m1[*]})"
echo "mpirun -np 2 (a core, a thread each):  median $(median "${m2[@]}") s  (${m2[*]})"

echo "== 3. the cost of a unit: box --cells 40 (1,500 blocks), --min-length 1 (no split)"
"$t" gen box --cells 40 -o flat.tets --quiet
for u in 15 1500; do
  p=() q=()
  for r in 1 2 3; do
    rm -rf f g
    p+=("$(seconds "$t" refine flat.tets -o f --units "$u" --min-length 1 --quiet)")
    q+=("$(seconds "${mpirun[@]}" --bind-to none -np 2 "$mpi" refine flat.tets -o g --units "$u" --min-length 1 --quiet)")
  done
  echo "$u units: one process median $(median "${p[@]}") s (${p[*]}); 2 ranks median $(median "${q[@]}") s (${q[*]})"
done
