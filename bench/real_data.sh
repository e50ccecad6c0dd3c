#!/usr/bin/env bash
# tetstream on real data: gmsh's tutorial t13 (a surface given as an STL file,
# remeshed and filled with tetrahedra by gmsh), refined toward that same
# surface turned into a level set, verified, exported, and a slice drawn
# headless to docs/t13_slice.png.
#
#   bash bench/real_data.sh [--bin build/release/stream/tetstream] [--dir DIR]
#
# Needs gmsh, gmsh-doc, python3-vtk9 and gnuplot-nox (bash .ci/quickstart bench
# installs them).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
bin=$root/build/release/stream/tetstream
dir=$root/bench-real-data
while (($#)); do
  case "$1" in
    --bin) bin=$(realpath "$2"); shift 2 ;;
    --dir) dir=$2; shift 2 ;;
    *) echo "usage: bash bench/real_data.sh [--bin PATH] [--dir DIR]" >&2; exit 2 ;;
  esac
done
mkdir -p "$dir"
cd "$dir"
doc=/usr/share/doc/gmsh-doc/doc/gmsh/tutorial
cp "$doc/t13.geo" .
gzip -dc "$doc/t13_data.stl.gz" > t13_data.stl

set -x
gmsh -3 -v 1 t13.geo -o t13.msh -format msh41
"$bin" import t13.msh -o t13.tets
"$bin" grid from-mesh t13_data.stl --voxel 0.5 --name surface -o t13.vdb
"$bin" refine t13.tets -o leaves.tets --grid t13.vdb --split surface --min-length 1.0 --report refine.json
"$bin" verify leaves.tets --input t13.tets
"$bin" export leaves.tets -o leaves.vtu
set +x

# A slice through the middle, drawn without a display: VTK cuts the leaves
# with a plane (vtkCutter) and gnuplot draws the cut edges.
/usr/bin/python3 - <<'EOF'
import vtk
reader = vtk.vtkXMLUnstructuredGridReader()
reader.SetFileName("leaves.vtu")
reader.Update()
grid = reader.GetOutput()
z0, z1 = grid.GetBounds()[4:6]
plane = vtk.vtkPlane()
plane.SetOrigin(0, 0, 0.5 * (z0 + z1))
plane.SetNormal(0, 0, 1)
cutter = vtk.vtkCutter()
cutter.SetCutFunction(plane)
cutter.SetInputData(grid)
cutter.Update()
edges = vtk.vtkExtractEdges()
edges.SetInputData(cutter.GetOutput())
edges.Update()
lines = edges.GetOutput()
with open("slice.txt", "w") as out:
    for c in range(lines.GetNumberOfCells()):
        ids = lines.GetCell(c).GetPointIds()
        for k in range(ids.GetNumberOfIds()):
            x, y, _ = lines.GetPoint(ids.GetId(k))
            out.write(f"{x} {y}\n")
        out.write("\n")
print(f"slice at z = {0.5 * (z0 + z1):.3f}: {lines.GetNumberOfCells()} edges")
EOF
gnuplot <<EOF
set terminal pngcairo size 1400,1100 font ",14"
set output "$root/docs/t13_slice.png"
set size ratio -1
unset key
set title "gmsh t13 (13,148 tetrahedra) refined toward its surface: 1.69 million leaves, slice z = mid"
set xlabel "x"
set ylabel "y"
plot "slice.txt" with lines lw 0.4 lc rgb "#1f4e79"
EOF
echo "wrote $root/docs/t13_slice.png"
