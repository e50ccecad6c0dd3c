#!/bin/sh
# tetstream: `tetstream surface` (marching tetrahedra over the leaves, the
# paper's §4) beside OpenVDB's tools::volumeToMesh on the same grid, whole
# commands, start-up included:
#
#   bench/surface.sh [TETSTREAM] [BENCH_SURFACE] [CELLS] [H] [THREADS]
#
# The grid benchmark's workload: a jittered Kuhn box of CELLS^3 x 6
# tetrahedra (gen box --jitter 0.1), the sphere level set at voxel H/2
# (grid sphere: centre 0.5, radius 0.3), refine --grid --split surface
# --min-length H. Then `tetstream surface` of the sampled level set, as cut
# and with --smooth 10, on THREADS threads: wall time and peak memory of
# each command (/usr/bin/time). Then tetstream-bench-surface measures both
# outputs and volumeToMesh's mesh of the grid alike (triangles, closedness,
# distance to the analytic sphere, smallest angles). Work files go to a
# temporary directory, removed at exit.
set -eu
tetstream=${1:-build/ci/stream/tetstream}
bench=${2:-build/ci/bench/tetstream-bench-surface}
cells=${3:-40}
h=${4:-0.005}
threads=${5:-2}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT INT TERM
voxel=$(awk -v h="$h" 'BEGIN { printf "%.10g", h / 2 }')
"$tetstream" gen box --cells "$cells" --jitter 0.1 -o "$work/box.tets" --quiet > /dev/null
"$tetstream" grid sphere --voxel "$voxel" -o "$work/sphere.vdb" > /dev/null
echo "surface: ${cells}^3 x 6 box (jitter 0.1), H = $h, voxel $voxel, $threads threads; $(nproc) cores, $(date -u +%Y-%m-%d)"
timed() {
    label=$1
    shift
    /usr/bin/time -f "%e %M" -o "$work/time" "$@" --quiet > "$work/out"
    read -r wall rss < "$work/time"
    printf '%-28s %7.2f s %6d MiB   %s\n' "$label" "$wall" $((rss / 1024)) "$(head -n 1 "$work/out")"
}
timed "refine" "$tetstream" refine "$work/box.tets" -o "$work/leaves.tets" --grid "$work/sphere.vdb" \
    --split surface --min-length "$h" --threads "$threads"
timed "surface" "$tetstream" surface "$work/leaves.tets" -o "$work/cut.ply" --threads "$threads"
timed "surface --smooth 10" "$tetstream" surface "$work/leaves.tets" -o "$work/smooth10.ply" --smooth 10 \
    --threads "$threads"
echo
"$bench" "$work/sphere.vdb" "$work/cut.ply" "$work/smooth10.ply"
