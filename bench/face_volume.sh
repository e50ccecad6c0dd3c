#!/bin/sh
# tetstream: the face and volume criteria of the paper's §4, in both forms:
# Fig. 4's face and inner points (`refine --split inner`) and derived edge
# marks (`refine --split marks`), whole commands, start-up included:
#
#   bench/face_volume.sh [TETSTREAM] [CELLS] [H] [THREADS]
#
# 1. The small-sphere workload of docs/criteria.md: the 4^3 Kuhn box in
#    chunks of 96 and two spheres far smaller than its cells, one inside a
#    tetrahedron, one about a face between two chunks. Refined with the
#    crossing rule alone, with --split inner and with --split marks;
#    verify's radius ratios; each sphere's surface (tetstream surface).
# 2. What each form costs where the edges already see the surface: the
#    grid benchmark's box (CELLS^3 x 6, jitter 0.1) toward the default
#    sphere at voxel H/2, crossing and surface rules at --min-length H, each
#    alone, with --split inner and with --split marks: wall time and peak memory
#    (/usr/bin/time), leaves, points made.
# Work files go to a temporary directory, removed at exit.
set -eu
tetstream=$(realpath "${1:-build/ci/stream/tetstream}")
cells=${2:-40}
h=${3:-0.01}
threads=${4:-2}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT INT TERM
timed() {
    label=$1
    shift
    /usr/bin/time -f "%e %M" -o "$work/time" "$@" --quiet > "$work/out"
    read -r wall rss < "$work/time"
    printf '%-34s %7.2f s %6d MiB   %s\n' "$label" "$wall" $((rss / 1024)) "$(head -n 1 "$work/out")"
    grep -E "Fig. 4|derived edge marks" "$work/out" || true
}
echo "face and volume criteria: $threads threads; $(nproc) cores, $(date -u +%Y-%m-%d)"
echo "== the small-sphere workload"
cd "$work"
"$tetstream" gen box --cells 4 --chunk-tets 96 -o box4.tets --quiet > /dev/null
"$tetstream" grid sphere --center 0.1875 0.125 0.0625 --radius 0.02 --voxel 0.004 --name inside \
    -o inside.vdb > /dev/null
"$tetstream" grid sphere --center 0.33333333 0.5 0.41666667 --radius 0.015 --voxel 0.003 --name seam \
    -o seam.vdb > /dev/null
rules="--grid inside.vdb --grid seam.vdb --split crossing@inside --split crossing@seam"
# shellcheck disable=SC2086
timed "crossing" "$tetstream" refine box4.tets -o edges.tets $rules --threads "$threads"
# shellcheck disable=SC2086
timed "crossing, inner" "$tetstream" refine box4.tets -o leaves.tets $rules --split inner --threads "$threads"
# shellcheck disable=SC2086
timed "crossing, marks" "$tetstream" refine box4.tets -o marked.tets $rules --split marks --threads "$threads"
for leaves in leaves marked; do
    "$tetstream" verify "$leaves.tets" --input box4.tets | grep -E "radius ratio|verify"
    for sphere in inside seam; do
        "$tetstream" surface "$leaves.tets" --attribute "$sphere" -o "$sphere.ply" --quiet | head -n 1
    done
done
echo "== the cost where edges see the surface: ${cells}^3 x 6 box, H = $h"
voxel=$(awk -v h="$h" 'BEGIN { printf "%.10g", h / 2 }')
"$tetstream" gen box --cells "$cells" --jitter 0.1 -o box.tets --quiet > /dev/null
"$tetstream" grid sphere --voxel "$voxel" -o sphere.vdb > /dev/null
for rule in crossing surface; do
    timed "$rule" "$tetstream" refine box.tets -o a.tets --grid sphere.vdb --split "$rule" --min-length "$h" \
        --threads "$threads"
    for form in inner marks; do
        timed "$rule, $form" "$tetstream" refine box.tets -o b.tets --grid sphere.vdb --split "$rule" \
            --split "$form" --min-length "$h" --threads "$threads"
    done
done
