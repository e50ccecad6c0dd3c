#!/usr/bin/env bash
# tetstream: the quality study of docs/quality.md, the paper's §4 open
# question: how the radius ratio of the leaves evolves with their level.
#
#   bash bench/quality.sh [TETSTREAM] [LEVELS_TOOL] [OUT_DIR]
#
# Three inputs: the Kuhn box (gen box --cells 4, 384 tetrahedra) and two
# gmsh meshes (the tutorials t5 and t13, made with `gmsh -3` and imported).
# Three rules on each:
#   uniform: every edge split (--max-length 1e-9 --min-length 1e-12),
#            --max-level 1, 2, ... (one run each; the box to 4, the meshes to 3);
#   surface: the built-in sphere, scaled to the mesh, --min-length H;
#   error:   --split error:1% on the sphere level set at voxel H/2.
# Each refined with tetstream, then smoothed (smooth --iterations 5), and
# the first two with VTK 9.1's vtkStreamingTessellator on the same input and
# rule (its octahedron diagonal fixed). LEVELS_TOOL
# (tetstream-bench-quality-levels) gives the radius ratio by level; the
# script prints Markdown tables of it and draws OUT_DIR/quality_<mesh>.png
# with gnuplot (a row a rule; tetstream, smoothed, VTK side by side). Needs
# gmsh, gmsh-doc, gnuplot-nox and the tool built with libvtk9-dev (bash
# .ci/quickstart bench installs them). Work files go to a temporary
# directory, removed at exit.
set -euo pipefail
tetstream=$(realpath "${1:-build/release/stream/tetstream}")
levels=$(realpath "${2:-build/release/bench/tetstream-bench-quality-levels}")
mkdir -p "${3:-docs}"
out=$(realpath "${3:-docs}")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT INT TERM
cd "$work"
doc=/usr/share/doc/gmsh-doc/doc/gmsh/tutorial
echo "quality study: $("$tetstream" --version); $(nproc) cores, $(date -u +%Y-%m-%d)"

# mesh NAME: NAME.tets
mesh() {
    case "$1" in
        box) "$tetstream" gen box --cells 4 -o box.tets --quiet > /dev/null ;;
        t5) gzip -dc "$doc/t5.geo.gz" > t5.geo
            gmsh -3 -v 1 t5.geo -o t5.msh -format msh41 > /dev/null
            "$tetstream" import t5.msh -o t5.tets --quiet > /dev/null 2>&1 ;;
        t13) cp "$doc/t13.geo" . && gzip -dc "$doc/t13_data.stl.gz" > t13_data.stl
             gmsh -3 -v 1 t13.geo -o t13.msh -format msh41 > /dev/null
             "$tetstream" import t13.msh -o t13.tets --quiet > /dev/null 2>&1 ;;
    esac
}

# table TITLE FILE: the "# level" lines as Markdown rows
table() {
    echo
    echo "$1"
    echo
    echo "| level | leaves | worst | 1st percentile | median | mean |"
    echo "|---|---|---|---|---|---|"
    awk '$1 == "#" && $2 == "level" { printf "| %s | %s | %s | %s | %s | %s |\n", $3, $5, $7, $9, $11, $13 }' "$2"
}

# json FILE KEY...: a value of a refine report
json() {
    /usr/bin/python3 -c "import json, sys; r = json.load(open(sys.argv[1]))
for k in sys.argv[2:]: r = r[k]
print(r if not isinstance(r, list) else ' '.join(map(str, r)))" "$@"
}

run() {
    name=$1 h=$2 deepest=$3
    mesh "$name"
    in=$name.tets
    echo
    echo "## $name: $("$tetstream" info "$in" | awk '$1 == "tetrahedra" { print $2 }') tetrahedra, H = $h"
    # uniform, one run a level
    uniform=() smoothed=()
    for level in $(seq 1 "$deepest"); do
        "$tetstream" refine "$in" -o "u$level.tets" --max-length 1e-9 --min-length 1e-12 --max-level "$level" \
            --quiet > /dev/null
        "$tetstream" smooth "u$level.tets" -o "us$level.tets" --iterations 5 --quiet > /dev/null
        uniform+=("u$level.tets") smoothed+=("us$level.tets")
    done
    "$levels" levels "${uniform[@]}" > "${name}_uniform_tetstream.dat"
    "$levels" levels "${smoothed[@]}" > "${name}_uniform_smoothed.dat"
    "$levels" vtk "$in" --uniform "$deepest" > "${name}_uniform_vtk.dat"
    # the built-in sphere, scaled to the mesh
    "$tetstream" refine "$in" -o s.tets --min-length "$h" --quiet --report s.json > /dev/null
    read -r cx cy cz <<< "$(json s.json criterion center)"
    radius=$(json s.json criterion radius)
    "$tetstream" smooth s.tets -o ss.tets --iterations 5 --quiet > /dev/null
    "$levels" levels s.tets > "${name}_surface_tetstream.dat"
    "$levels" levels ss.tets > "${name}_surface_smoothed.dat"
    "$levels" vtk "$in" --sphere "$cx" "$cy" "$cz" "$radius" "$h" > "${name}_surface_vtk.dat"
    # an error criterion on the sphere's level set
    voxel=$(awk -v h="$h" 'BEGIN { printf "%.10g", h / 2 }')
    "$tetstream" grid sphere --center "$cx" "$cy" "$cz" --radius "$radius" --voxel "$voxel" -o g.vdb > /dev/null
    "$tetstream" refine "$in" -o e.tets --grid g.vdb --split error:1% --min-length "$h" --quiet > /dev/null
    "$tetstream" smooth e.tets -o es.tets --iterations 5 --quiet > /dev/null
    "$levels" levels e.tets > "${name}_error_tetstream.dat"
    "$levels" levels es.tets > "${name}_error_smoothed.dat"
    for rule in uniform surface error; do
        table "### $name, $rule: tetstream" "${name}_${rule}_tetstream.dat"
        table "### $name, $rule: tetstream, smoothed 5 times" "${name}_${rule}_smoothed.dat"
        [ -f "${name}_${rule}_vtk.dat" ] && table "### $name, $rule: VTK vtkStreamingTessellator" "${name}_${rule}_vtk.dat"
    done
    draw "$name"
}

# draw NAME: OUT_DIR/quality_NAME.png, a row a rule, a column a tool
draw() {
    gnuplot <<GNUPLOT
set terminal pngcairo size 1500,1200 font ",10"
set output "$out/quality_$1.png"
set multiplot layout 3,3 title "$1: fraction of each level's leaves by radius ratio"
set key top left autotitle columnhead noenhanced
set xrange [0:1]
set yrange [0:*]
set xlabel "radius ratio"
do for [rule in "uniform surface error"] {
    do for [tool in "tetstream smoothed vtk"] {
        file = sprintf("$1_%s_%s.dat", rule, tool)
        set title sprintf("%s, %s", rule, tool eq "smoothed" ? "tetstream smoothed 5x" : tool eq "vtk" ? "VTK vtkStreamingTessellator" : "tetstream")
        if (system("test -f " . file . " && echo 1 || echo 0") + 0) {
            n = system("awk '!/^#/ { print NF; exit }' " . file) + 0
            plot for [c=2:n] file using 1:c with steps lw 1.5
        } else {
            unset key
            set label 1 "no peer run for this rule" at 0.3, 0.5
            plot 2 notitle
            unset label 1
            set key top left autotitle columnhead noenhanced
        }
    }
}
unset multiplot
GNUPLOT
}

run box 0.01 4
run t5 0.01 3
run t13 0.9 3
