#!/bin/sh
# tetstream whole-command benchmark: what a user runs, start-up included.
#
#   bench/whole_command.sh [TETSTREAM] [CELLS] [H] [ROUNDS]
#
# The grid benchmark's workload through the command line: a jittered Kuhn box
# of CELLS^3 x 6 tetrahedra (gen box), a sphere level set r = 0.3 at voxel
# H/2 written to a .vdb file (grid sphere, three voxels each side), then
#   tetstream refine box.tets -o leaves.tets --grid sphere.vdb \
#       --split surface --min-length H --threads T
# on 1 and 2 threads, alternating, ROUNDS times each. For each run: the wall
# time of the whole command (process start to exit, /usr/bin/time), the
# report's start-up (prepare_seconds), of it the grid file read and checked
# (grid_read_seconds) and the bricks and the band's exterior laid out
# (grid_layout_seconds), the pipeline (seconds), and the leaves per second
# of each. Defaults: build/ci/stream/tetstream, 40 cells, H = 0.005 (the demo's
# workload); H = 0.0025 is the grid benchmark's finest (about 12 million
# leaves). Work files go to a temporary directory, removed at exit.
set -eu
tetstream=${1:-build/ci/stream/tetstream}
cells=${2:-40}
h=${3:-0.005}
rounds=${4:-3}
voxel=$(awk -v h="$h" 'BEGIN { printf "%.10g", h / 2 }')
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT INT TERM
"$tetstream" gen box --cells "$cells" -o "$work/box.tets" > /dev/null
"$tetstream" grid sphere --voxel "$voxel" -o "$work/sphere.vdb" > /dev/null
echo "whole command: $(basename "$tetstream") refine, ${cells}^3 x 6 box, sphere voxel $voxel, --min-length $h"
echo "threads  wall_s  startup_s  (read_s  layout_s)  pipeline_s  leaves  whole_Mleaves_s  pipeline_Mleaves_s  startup/pipeline"
round=0
while [ "$round" -lt "$rounds" ]; do
    for threads in 1 2; do
        rm -f "$work/leaves.tets" "$work/report.json"
        /usr/bin/time -f "%e" -o "$work/time" "$tetstream" refine "$work/box.tets" -o "$work/leaves.tets" \
            --grid "$work/sphere.vdb" --split surface --min-length "$h" --threads "$threads" \
            --report "$work/report.json" > /dev/null
        /usr/bin/python3 - "$work/report.json" "$(cat "$work/time")" "$threads" <<'EOF'
import json, sys
report = json.load(open(sys.argv[1]))
wall, threads = float(sys.argv[2]), sys.argv[3]
criterion = report["criterion"]
startup = criterion["prepare_seconds"]
read, layout = criterion.get("grid_read_seconds", float("nan")), criterion.get("grid_layout_seconds", float("nan"))
pipeline = report["seconds"]
leaves = report["leaves"]
print(f"{threads:>7}  {wall:6.2f}  {startup:9.3f}  ({read:6.3f}  {layout:8.3f})  {pipeline:10.3f}  {leaves}  {leaves / wall * 1e-6:15.2f}"
      f"  {leaves / pipeline * 1e-6:18.2f}  {startup / pipeline:16.3f}")
EOF
    done
    round=$((round + 1))
done
