#!/usr/bin/env bash
# tetstream memory benchmark: peak RSS of `tetstream refine` (GNU time -v)
# as the input and the output grow, at default settings. Writes a Markdown
# table to stdout; the files go to a scratch directory (default ./bench-memory,
# needs about 30 GB free for the largest run).
#
#   bash bench/memory.sh [--quick] [--huge | --huge-only] [--bin build/release/stream/tetstream] [--dir DIR]
#
# --quick: only the small runs (a minute). --huge: add a run whose output is
# larger than this machine's RAM (output size chosen from /proc/meminfo);
# --huge-only: that run alone.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/release/stream/tetstream
dir=bench-memory
quick=0
huge=0
huge_only=0
while (($#)); do
  case "$1" in
    --bin) bin=$2; shift 2 ;;
    --dir) dir=$2; shift 2 ;;
    --quick) quick=1; shift ;;
    --huge) huge=1; shift ;;
    --huge-only) huge=1; huge_only=1; shift ;;
    *) echo "usage: bash bench/memory.sh [--quick] [--huge | --huge-only] [--bin PATH] [--dir DIR]" >&2; exit 2 ;;
  esac
done
[ -x "$bin" ] || { echo "bench/memory.sh: $bin not built (bash .ci/quickstart demo builds it)" >&2; exit 2; }
[ -x /usr/bin/time ] || { echo "bench/memory.sh: needs GNU time (apt-get install time)" >&2; exit 2; }
mkdir -p "$dir"

# run LABEL INPUT_CELLS H [extra refine options]: gen box (cached), refine, report.
run() {
  local label=$1 cells=$2 h=$3
  shift 3
  local box="$dir/box-$cells.tets" out="$dir/leaves.tets"
  [ -f "$box" ] || "$bin" gen box --cells "$cells" --jitter 0.1 -o "$box" --quiet > /dev/null
  rm -f "$out"
  local log="$dir/time.log"
  /usr/bin/time -v "$bin" refine "$box" -o "$out" --min-length "$h" --quiet --report "$dir/report.json" "$@" \
    > /dev/null 2> "$log"
  local rss wall tets leaves bytes secs
  rss=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$log")
  wall=$(awk -F': ' '/Elapsed \(wall clock\)/ {print $2}' "$log")
  tets=$(sed -n 's/.*"input_tetrahedra": \([0-9]*\).*/\1/p' "$dir/report.json")
  leaves=$(sed -n 's/.*"leaves": \([0-9]*\).*/\1/p' "$dir/report.json" | head -1)
  bytes=$(sed -n 's/.*"output_bytes": \([0-9]*\).*/\1/p' "$dir/report.json")
  secs=$(sed -n 's/.*"seconds": \([0-9.e+-]*\).*/\1/p' "$dir/report.json")
  awk -v l="$label" -v c="$cells" -v t="$tets" -v n="$leaves" -v b="$bytes" -v s="$secs" -v w="$wall" -v r="$rss" \
    'BEGIN { printf "| %s | %s | %s | %s | %.2f | %.1f | %s | %.0f |\n", l, c, t, n, b / 1073741824, n / s / 1e6, w, r / 1024 }'
  rm -f "$out"
}

echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.1f GiB", $2 / 1048576}' /proc/meminfo) RAM; $(date -u +%Y-%m-%d)"
echo
echo '| run | box cells | input tetrahedra | leaves | output GiB | Mleaves/s | wall | peak RSS MiB |'
echo '|---|---|---|---|---|---|---|---|'
if ((!huge_only)); then
# Inputs of 10^5, 10^6, 10^7 tetrahedra, each refined about two levels near the sphere.
run "input 10^5" 26 0.0154
run "input 10^6" 56 0.0071
((quick)) && exit 0
run "input 10^7" 119 0.0034
# Leaves grow as 1/h^2 (a band around the sphere): 3.3e6 at h = 0.005.
run "output 10^7" 40 0.00286
run "output 10^8" 40 0.000906
run "output 5x10^8" 40 0.00037
fi
if ((huge)); then
  # Leaves of about 16 bytes (format 2.0); 1/h^2 overestimates by ~15 %: aim at about 1.2x this machine's RAM.
  ram=$(awk '/MemTotal/ {print $2 * 1024}' /proc/meminfo)
  h=$(awk -v ram="$ram" 'BEGIN { printf "%.6g", 0.005 * sqrt(3.3e6 * 16 / (ram * 1.4)) }')
  run "output > RAM" 40 "$h"
fi
