#!/bin/sh
# tetstream: `tetstream smooth` (smart Laplacian smoothing with the input's
# vertices, edges and faces kept, the paper's §4) on the core benchmark's
# workload, whole commands, start-up included:
#
#   bench/smooth.sh [TETSTREAM] [CELLS] [H] [THREADS] [ITERATIONS...]
#
# A jittered Kuhn box of CELLS^3 x 6 tetrahedra (gen box --jitter 0.1),
# refined around the built-in analytic sphere to --min-length H, then
# smoothed with each number of iterations (default 1, 5 and 10) on THREADS
# threads. For each: wall time and peak memory (/usr/bin/time), passes, the
# radius ratio before and after (worst, 1st percentile, median, from the
# report), and `verify --input` of the result, which must pass. Work files
# go to a temporary directory, removed at exit.
set -eu
tetstream=${1:-build/ci/stream/tetstream}
cells=${2:-40}
h=${3:-0.005}
threads=${4:-2}
shift $(($# < 4 ? $# : 4))
iterations=${*:-1 5 10}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT INT TERM
"$tetstream" gen box --cells "$cells" --jitter 0.1 -o "$work/box.tets" --quiet > /dev/null
/usr/bin/time -f "%e %M" -o "$work/time" "$tetstream" refine "$work/box.tets" -o "$work/leaves.tets" \
    --min-length "$h" --threads "$threads" --quiet --report "$work/refine.json" > /dev/null
echo "smooth: ${cells}^3 x 6 box (jitter 0.1), analytic sphere, H = $h, $threads threads; $(nproc) cores, $(date -u +%Y-%m-%d)"
echo "refine: $(/usr/bin/python3 -c "import json; print(json.load(open('$work/refine.json'))['leaves'])") leaves, $(cut -d' ' -f1 "$work/time") s"
echo "iterations  wall_s  peak_MiB  passes  worst         p1             median         verify"
for k in $iterations; do
    rm -f "$work/smooth.tets"
    /usr/bin/time -f "%e %M" -o "$work/time" "$tetstream" smooth "$work/leaves.tets" -o "$work/smooth.tets" \
        --iterations "$k" --threads "$threads" --quiet --report "$work/smooth.json" > /dev/null
    verdict=$("$tetstream" verify "$work/smooth.tets" --input "$work/box.tets" --threads "$threads" --quiet |
        tail -n 1)
    /usr/bin/python3 - "$work/smooth.json" "$work/time" "$k" "$verdict" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
wall, rss = open(sys.argv[2]).read().split()
b, a = r["radius_ratio_before"], r["radius_ratio_after"]
print("%10s %7.2f %9.0f %7d  %.4f->%.4f  %.4f->%.4f  %.4f->%.4f  %s" % (
    sys.argv[3], float(wall), int(rss) / 1024, r["passes"], b["worst"], a["worst"], b["p1"], a["p1"],
    b["median"], a["median"], sys.argv[4]))
PY
done
