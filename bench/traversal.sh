#!/bin/sh
# tetstream: depth-first against breadth-first refinement (the paper's §2),
# whole commands, start-up included, on the benchmark workloads:
#
#   bench/traversal.sh [TETSTREAM] [CELLS] [THREADS] [ROUNDS]
#
# A jittered Kuhn box of CELLS^3 x 6 tetrahedra (gen box --jitter 0.1), then
#   core:  tetstream refine box.tets -o leaves.tets --min-length 0.005
#          (the built-in analytic sphere: the core benchmark's rule)
#   grid:  the same with --grid sphere.vdb --split surface, the sphere level
#          set at voxel H/2 (grid sphere), for H = 0.005 and 0.0025 (the grid
#          benchmark's workloads)
# each with --traversal depth-first and breadth-first, alternating, ROUNDS
# times, on THREADS threads. For each run: the wall time (/usr/bin/time),
# peak resident memory, and from the report the leaves, criterion calls and
# edge decisions per leaf, grid samples per leaf, the elements refined
# depth-first past the breadth-first budget, and the content digest (the
# same for both traversals, or the script fails). Work files go to a
# temporary directory, removed at exit.
set -eu
tetstream=${1:-build/ci/stream/tetstream}
cells=${2:-40}
threads=${3:-2}
rounds=${4:-2}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT INT TERM
"$tetstream" gen box --cells "$cells" --jitter 0.1 -o "$work/box.tets" --quiet > /dev/null
echo "traversals: $(basename "$tetstream") refine, ${cells}^3 x 6 box (jitter 0.1), $threads threads; $(nproc) cores, $(date -u +%Y-%m-%d)"
echo "workload        traversal      wall_s  peak_MiB     leaves  calls/leaf  decisions/leaf  samples/leaf  past_budget  digest"
# run WORKLOAD H [GRID ARGS...]
run() {
    workload=$1
    h=$2
    shift 2
    digests=""
    round=1
    while [ "$round" -le "$rounds" ]; do
        for traversal in depth-first breadth-first; do
            rm -f "$work/leaves.tets"
            /usr/bin/time -f "%e %M" -o "$work/time" "$tetstream" refine "$work/box.tets" -o "$work/leaves.tets" \
                --min-length "$h" "$@" --traversal "$traversal" --threads "$threads" --quiet \
                --report "$work/report.json" > /dev/null
            line=$(/usr/bin/python3 - "$work/report.json" "$work/time" "$workload" "$traversal" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
wall, rss = open(sys.argv[2]).read().split()
n = r["leaves"]
samples = r["criterion"].get("grid_samples")
print("%-15s %-13s %7.2f %9.0f %10d %11.3f %15.3f %13s %12d  %s" % (
    sys.argv[3], sys.argv[4], float(wall), int(rss) / 1024, n, r["criterion_calls"] / n,
    r["edge_decisions"] / n, "-" if samples is None else "%.3f" % (samples / n),
    r["breadth_first_elements_refined_depth_first"], r["file"]["digest"]))
EOF
)
            echo "$line"
            digests="$digests ${line##* }"
        done
        round=$((round + 1))
    done
    if [ "$(echo "$digests" | tr ' ' '\n' | sed '/^$/d' | sort -u | wc -l)" -ne 1 ]; then
        echo "traversal.sh: the digests of $workload differ:$digests" >&2
        exit 1
    fi
}
run core 0.005
for h in 0.005 0.0025; do
    voxel=$(awk -v h="$h" 'BEGIN { printf "%.10g", h / 2 }')
    "$tetstream" grid sphere --voxel "$voxel" -o "$work/sphere.vdb" > /dev/null
    run "grid H=$h" "$h" --grid "$work/sphere.vdb" --split surface
done
