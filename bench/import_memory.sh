#!/bin/sh
# tetstream: import in memory and in bounded memory (--memory-mib), whole
# commands, start-up included:
#
#   bench/import_memory.sh [TETSTREAM] [CLMAX] [KUHN_CELLS]
#
# 1. The gmsh box with an inner ball (tests/box_ball.geo; two regions, four
#    boundary tags) meshed at cell size CLMAX (default 0.012: 5.2 million
#    tetrahedra, 239 MB of binary MSH 4.1; gmsh takes about 6 minutes on one
#    core; CLMAX "none" skips this part, a path to a .msh uses that mesh):
#    import in memory, and in 256, 64 and 32 MiB; then the same for the
#    mesh as `export` writes it to .vtu (raw appended) and as VTK's writer
#    rewrites that (raw appended zlib blocks; its default, appended base64
#    zlib) and meshio's (its default, inline base64 zlib). Wall time, peak
#    resident memory (/usr/bin/time), the content digests (the same for
#    each file).
# 2. The Kuhn cube of tests/kuhn_msh.py (KUHN_CELLS^3 x 6 tetrahedra, default
#    70: 2.06 million) under `ulimit -v 256000`: the in-memory import runs out
#    of memory, the bounded one writes the unlimited import's file; then
#    the same for the cube exported to .vtu.
# 3. The same cube with point and cell data (kuhn_msh.py --data: three
#    point fields, a level, four cell values from $ElementData), in memory
#    and in 256, 64 and 32 MiB, as .msh and as `export` writes it to .vtu.
# Work files go to a temporary directory, removed at exit.
set -eu
tetstream=$(realpath "${1:-build/ci/stream/tetstream}")
here=$(realpath "$(dirname "$0")")
clmax=${2:-0.012}
cells=${3:-70}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT INT TERM
cd "$work"
timed() {
    label=$1
    shift
    /usr/bin/time -f "%e %M" -o time "$@" --quiet > out 2>&1 || true
    # The last line: a failed command's status comes first.
    read -r wall rss <<EOF
$(tail -n 1 time)
EOF
    printf '%-28s %7.2f s %6d MiB   %s\n' "$label" "$wall" $((rss / 1024)) "$(head -n 1 out)"
}
digest() {
    "$tetstream" info "$1" | sed -n 's/.*content digest \([0-9a-f]*\).*/\1/p'
}
in_memory_and_bounded() {
    echo "$1: $(stat -L -c %s "$1") bytes"
    timed "in memory" "$tetstream" import "$1" -o memory.tets
    for m in 256 64 32; do
        timed "--memory-mib $m" "$tetstream" import "$1" -o "m$m.tets" --memory-mib "$m"
    done
    echo "digests: $(digest memory.tets) $(digest m256.tets) $(digest m64.tets) $(digest m32.tets)"
}
echo "import memory: $(nproc) cores, $(date -u +%Y-%m-%d)"
if [ "$clmax" != none ]; then
if [ -f "$clmax" ]; then
    echo "== $clmax"
    ln -s "$(realpath "$clmax")" ball.msh
else
    echo "== gmsh box with a ball, -clmax $clmax"
    gmsh -3 -v 1 "$here/../tests/box_ball.geo" -clmax "$clmax" -format msh41 -bin -nt 1 -o ball.msh
fi
in_memory_and_bounded ball.msh
"$tetstream" export memory.tets -o ball.vtu --quiet > /dev/null
rm -f ball.msh memory.tets m*.tets
in_memory_and_bounded ball.vtu
/usr/bin/python3 -c "import sys, meshio, vtk
r = vtk.vtkXMLUnstructuredGridReader(); r.SetFileName(sys.argv[1]); r.Update()
def write(name, setup):
    w = vtk.vtkXMLUnstructuredGridWriter(); w.SetInputData(r.GetOutput()); w.SetFileName(name)
    setup(w); assert w.Write() == 1
write('ball_zlib.vtu', lambda w: w.SetEncodeAppendedData(0))
write('ball_vtk_default.vtu', lambda w: None)
meshio.write('ball_meshio.vtu', meshio.read(sys.argv[1]))" ball.vtu
rm -f ball.vtu memory.tets m*.tets
for v in zlib vtk_default meshio; do
    in_memory_and_bounded "ball_$v.vtu"
    rm -f "ball_$v.vtu" memory.tets m*.tets
done
fi
echo "== Kuhn cube, $cells^3 x 6, under ulimit -v 256000"
/usr/bin/python3 "$here/../tests/kuhn_msh.py" "$cells" kuhn.msh
"$tetstream" import kuhn.msh -o unlimited.tets --quiet > /dev/null
timed "in memory, limited" sh -c "ulimit -v 256000 && exec '$tetstream' import kuhn.msh -o limited.tets \"\$@\"" sh
timed "--memory-mib 32, limited" sh -c "ulimit -v 256000 && exec '$tetstream' import kuhn.msh -o bounded.tets --memory-mib 32 \"\$@\"" sh
echo "digests: unlimited $(digest unlimited.tets), bounded $(digest bounded.tets); limited in memory: $(test -e limited.tets && echo written || echo 'no file')"
echo "== the cube as .vtu, under ulimit -v 256000"
"$tetstream" export unlimited.tets -o kuhn.vtu --quiet > /dev/null
rm -f kuhn.msh unlimited.tets bounded.tets
echo "kuhn.vtu: $(stat -c %s kuhn.vtu) bytes"
timed "in memory, unlimited" "$tetstream" import kuhn.vtu -o unlimited.tets
timed "in memory, limited" sh -c "ulimit -v 256000 && exec '$tetstream' import kuhn.vtu -o limited.tets \"\$@\"" sh
timed "--memory-mib 32, limited" sh -c "ulimit -v 256000 && exec '$tetstream' import kuhn.vtu -o bounded.tets --memory-mib 32 \"\$@\"" sh
echo "digests: unlimited $(digest unlimited.tets), bounded $(digest bounded.tets); limited in memory: $(test -e limited.tets && echo written || echo 'no file')"
rm -f kuhn.vtu unlimited.tets bounded.tets limited.tets
echo "== Kuhn cube, $cells^3 x 6, with point and cell data"
/usr/bin/python3 "$here/../tests/kuhn_msh.py" "$cells" kuhn_data.msh --data
in_memory_and_bounded kuhn_data.msh
"$tetstream" export memory.tets -o kuhn_data.vtu --quiet > /dev/null
rm -f kuhn_data.msh memory.tets m*.tets
in_memory_and_bounded kuhn_data.vtu
