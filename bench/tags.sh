#!/bin/sh
# tetstream: what tagged files (format 3.0: element, region and boundary
# tags, and carried point data) cost, whole commands, start-up included:
#
#   bench/tags.sh [TETSTREAM] [CELLS] [H] [THREADS]
#
# 1. One mesh, untagged and tagged: the Kuhn box (CELLS^3 x 6, jitter 0.1)
#    as `gen box` writes it (untagged, format 2.0), and the same box
#    exported to .msh and imported (tagged: every tetrahedron names its
#    element). Each refined toward the default sphere at --min-length H and
#    its leaves exported to .vtu, .msh and .vtkhdf: wall time and peak memory
#    (/usr/bin/time), bytes a leaf.
# 2. The gmsh box with an inner ball of tests/stream_tags.cpp (box_ball.geo), meshed finer
#    (two regions; four boundary tags: the two ends, floor and roof, and the
#    sphere between the regions): import (matching the tagged triangles to
#    faces), refine toward the sphere at --min-length H, export to .msh, .vtu
#    and .vtkhdf.
# Work files go to a temporary directory, removed at exit.
set -eu
tetstream=$(realpath "${1:-build/ci/stream/tetstream}")
geo=$(realpath "$(dirname "$0")/../tests/box_ball.geo")
cells=${2:-40}
h=${3:-0.005}
threads=${4:-2}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT INT TERM
timed() {
    label=$1
    shift
    /usr/bin/time -f "%e %M" -o "$work/time" "$@" --quiet > "$work/out"
    read -r wall rss < "$work/time"
    printf '%-30s %7.2f s %6d MiB   %s\n' "$label" "$wall" $((rss / 1024)) \
        "$(grep -m 1 -E 'leaves from|tetrahedra, ' "$work/out")"
}
bytes_a_leaf() {
    "$tetstream" info "$1" | sed -n 's/.*; \([0-9.]*\) bytes a tetrahedron/\1/p'
}
echo "tagged files: $threads threads; $(nproc) cores, $(date -u +%Y-%m-%d)"
cd "$work"
echo "== the ${cells}^3 x 6 box, untagged and tagged"
"$tetstream" gen box --cells "$cells" --jitter 0.1 -o plain.tets --quiet > /dev/null
"$tetstream" export plain.tets -o box.msh --quiet > /dev/null
timed "import (tagged)" "$tetstream" import box.msh -o tagged.tets
for kind in plain tagged; do
    timed "refine $kind" "$tetstream" refine $kind.tets -o $kind.leaves.tets --min-length "$h" --threads "$threads"
    echo "    $(bytes_a_leaf $kind.leaves.tets) bytes a leaf"
    timed "export $kind .vtu" "$tetstream" export $kind.leaves.tets -o $kind.vtu --threads "$threads"
    timed "export $kind .msh" "$tetstream" export $kind.leaves.tets -o $kind.msh --threads "$threads"
    timed "export $kind .vtkhdf" "$tetstream" export $kind.leaves.tets -o $kind.vtkhdf --threads "$threads"
    ls -l $kind.vtu $kind.msh $kind.vtkhdf | awk '{printf "    %s %.1f MB\n", $9, $5 / 1e6}'
done
echo "== gmsh's box with an inner ball: two regions, four boundary tags"
gmsh -3 -v 1 "$geo" -clmax 0.02 -o ball.msh -format msh41 -bin > /dev/null
timed "import ball.msh" "$tetstream" import ball.msh -o ball.tets
"$tetstream" grid sphere --center 1 0.5 0.5 --radius 0.3 --voxel "$(echo "$h" | awk '{print $1 / 2}')" \
    -o ball.vdb > /dev/null
timed "refine --split crossing" "$tetstream" refine ball.tets -o ball.leaves.tets --grid ball.vdb --split crossing \
    --min-length "$h" --threads "$threads"
echo "    $(bytes_a_leaf ball.leaves.tets) bytes a leaf"
timed "export .msh" "$tetstream" export ball.leaves.tets -o ball.leaves.msh --threads "$threads"
timed "export .vtu" "$tetstream" export ball.leaves.tets -o ball.leaves.vtu --threads "$threads"
timed "export .vtkhdf" "$tetstream" export ball.leaves.tets -o ball.leaves.vtkhdf --threads "$threads"
