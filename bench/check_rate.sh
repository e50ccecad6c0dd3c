#!/bin/sh
# tetstream: checking a job against making it. Whole commands, start-up
# included, on the same file:
#
#   bench/check_rate.sh [TETSTREAM] [CELLS] [H] [ROUNDS] [CRITERION]
#
# gen box --cells CELLS --jitter 0.1, then ROUNDS times, alternating:
#   tetstream refine box.tets -o leaves.tets --min-length H [CRITERION] --threads T
#   tetstream verify leaves.tets --input box.tets --threads T
#   tetstream export leaves.tets -o leaves.vtu --threads T
# for T = 1 and 2. CRITERION: "sphere" (the built-in analytic sphere, the
# default: the cheapest refine there is, so the hardest rate to match) or
# "grid" (a sphere level set at voxel H/2 written by `grid sphere`,
# --split surface: the grid benchmark's workload). Prints, for each command,
# the wall time (/usr/bin/time), the leaves per second of the whole command
# and its peak resident memory, and each check's rate over the refine's of
# the same round and thread count. Work files go to a temporary directory
# (the leaves and the .vtu: about 70 bytes a leaf), removed at exit.
set -eu
tetstream=${1:-build/ci/stream/tetstream}
cells=${2:-40}
h=${3:-0.002}
rounds=${4:-3}
criterion=${5:-sphere}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT INT TERM
"$tetstream" gen box --cells "$cells" --jitter 0.1 -o "$work/box.tets" --quiet > /dev/null
set --
if [ "$criterion" = grid ]; then
    voxel=$(awk -v h="$h" 'BEGIN { printf "%.10g", h / 2 }')
    "$tetstream" grid sphere --voxel "$voxel" -o "$work/sphere.vdb" > /dev/null
    set -- --grid "$work/sphere.vdb" --split surface
fi
echo "check rate: $(basename "$tetstream"), ${cells}^3 x 6 box (jitter 0.1), --min-length $h, criterion $criterion; $(nproc) cores, $(date -u +%Y-%m-%d)"
echo "round threads command  wall_s  Mleaves_s  peak_MiB  rate/refine"
# timed LABEL COMMAND...: runs it, sets $wall and $rss (KiB).
timed() {
    /usr/bin/time -f "%e %M" -o "$work/time" "$@" > /dev/null
    wall=$(cut -d' ' -f1 "$work/time")
    rss=$(cut -d' ' -f2 "$work/time")
}
round=1
while [ "$round" -le "$rounds" ]; do
    for threads in 1 2; do
        rm -f "$work/leaves.tets" "$work/leaves.vtu"
        timed "$tetstream" refine "$work/box.tets" -o "$work/leaves.tets" --min-length "$h" "$@" \
            --threads "$threads" --quiet --report "$work/report.json"
        leaves=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["leaves"])' \
            "$work/report.json")
        refine_wall=$wall
        for command in refine verify export; do
            case $command in
                verify) timed "$tetstream" verify "$work/leaves.tets" --input "$work/box.tets" --threads "$threads" --quiet ;;
                export) timed "$tetstream" export "$work/leaves.tets" -o "$work/leaves.vtu" --threads "$threads" --quiet ;;
            esac
            awk -v r="$round" -v t="$threads" -v c="$command" -v w="$wall" -v n="$leaves" -v m="$rss" -v rw="$refine_wall" \
                'BEGIN { printf "%5d %7d %-7s %7.2f %10.2f %9.0f %11.2f\n", r, t, c, w, n / w / 1e6, m / 1024, rw / w }'
        done
    done
    round=$((round + 1))
done
echo "leaves: $leaves"
