#!/usr/bin/env bash
# Seed corpora for the fuzz targets, made by the program itself (nothing
# committed): small .tets files (a mesh, its leaves, a multi-chunk file),
# the meshes export writes from them, tagged with the importer's format
# byte, option texts, closed surfaces in each format (tagged likewise), and
# small .vdb files as `grid` writes them.
#   bash tests/fuzz/make_seeds.sh OUTDIR TETSTREAM
set -euo pipefail
out=$1
tetstream=$2
rm -rf "$out"
mkdir -p "$out/tets_reader" "$out/payload" "$out/import" "$out/options" "$out/surface" "$out/vdb" "$out/work"
w=$out/work
"$tetstream" gen box --cells 1 -o "$w/one.tets" --quiet >/dev/null
"$tetstream" gen box --cells 2 --chunk-tets 12 -o "$w/chunks.tets" --quiet >/dev/null
"$tetstream" refine "$w/one.tets" -o "$w/leaves.tets" --min-length 0.4 --quiet >/dev/null
cp "$w/one.tets" "$w/chunks.tets" "$w/leaves.tets" "$out/tets_reader/"
# A tagged mesh (format 3.0: import writes one) and its leaves.
"$tetstream" export "$w/one.tets" -o "$w/plain.msh" --quiet >/dev/null
"$tetstream" import "$w/plain.msh" -o "$w/tagged.tets" --quiet >/dev/null
"$tetstream" refine "$w/tagged.tets" -o "$w/tagged_leaves.tets" --min-length 0.4 --quiet >/dev/null
cp "$w/tagged.tets" "$w/tagged_leaves.tets" "$out/tets_reader/"
# The first chunk's payload of a file, as fuzz_payload.cpp takes it: a byte
# (bit 0: version 2, with bit 4 version 3; bits 1..3: attributes; bits 5..7:
# cell values), V and T as u16, the payload. A tagged file's first chunk
# follows its tag list.
payload_seed() {  # FILE ATTRIBUTES OUT [TAGGED [CELL_VALUES]]
  local v t p at=512 version=1
  if [ -n "${4:-}" ]; then
    at=$((512 + $(od -An -t u8 -j 360 -N 8 "$1" | tr -d ' ')))
    version=$((17 | ${5:-0} << 5))
  fi
  v=$(od -An -t u8 -j $((at + 8)) -N 8 "$1" | tr -d ' ')
  t=$(od -An -t u8 -j $((at + 16)) -N 8 "$1" | tr -d ' ')
  p=$(od -An -t u8 -j $((at + 40)) -N 8 "$1" | tr -d ' ')
  { printf "$(printf '\\x%02x\\x%02x\\x%02x\\x%02x\\x%02x' $((version | $2 << 1)) $((v & 255)) $((v >> 8)) $((t & 255)) $((t >> 8)))"
    dd if="$1" bs=1 skip=$((at + 64)) count="$p" status=none; } >"$3"
}
payload_seed "$w/one.tets" 0 "$out/payload/mesh"
payload_seed "$w/chunks.tets" 0 "$out/payload/chunk"
payload_seed "$w/leaves.tets" 1 "$out/payload/leaves"
payload_seed "$w/tagged.tets" 0 "$out/payload/tagged" tagged
payload_seed "$w/tagged_leaves.tets" 1 "$out/payload/tagged_leaves" tagged
# Cell values (format 3.1): the Kuhn cube with point data and four values
# from $ElementData, as imported and exported to .vtu.
/usr/bin/python3 "$(dirname "$0")/../kuhn_msh.py" 2 "$w/cells.msh" --data
"$tetstream" import "$w/cells.msh" -o "$w/cells.tets" --quiet >/dev/null
"$tetstream" export "$w/cells.tets" -o "$w/cells.vtu" --quiet >/dev/null
cp "$w/cells.tets" "$out/tets_reader/"
payload_seed "$w/cells.tets" 4 "$out/payload/cells" tagged 4
"$tetstream" export "$w/one.tets" -o "$w/one.msh" --quiet >/dev/null
"$tetstream" export "$w/one.tets" -o "$w/one.mesh" --quiet >/dev/null
"$tetstream" export "$w/one.tets" -o "$w/one.vtu" --quiet >/dev/null
# The importer's format byte: 0 .msh, 1 .mesh, 2 .vtu, 3 .vtk, 4 TetGen's .node, .ele and .face cut at zero
# bytes, 5 .msh and 6 .vtu in bounded memory (fuzz_import.cpp).
{ printf '\x00'; cat "$w/one.msh"; } >"$out/import/binary.msh"
/usr/bin/python3 "$(dirname "$0")/../kuhn_msh.py" 2 "$w/kuhn.msh"
{ printf '\x05'; cat "$w/kuhn.msh"; } >"$out/import/bounded.msh"
# The cube as VTK writes it in zlib blocks of 512 bytes: raw appended,
# base64 appended (VTK's default) and inline base64.
"$tetstream" import "$w/kuhn.msh" -o "$w/kuhn.tets" --quiet >/dev/null
"$tetstream" export "$w/kuhn.tets" -o "$w/kuhn.vtu" --quiet >/dev/null
/usr/bin/python3 -c "import sys, vtk
r = vtk.vtkXMLUnstructuredGridReader(); r.SetFileName(sys.argv[1]); r.Update()
def write(name, setup):
    w = vtk.vtkXMLUnstructuredGridWriter(); w.SetInputData(r.GetOutput()); w.SetFileName(sys.argv[2] + name)
    w.SetBlockSize(512); setup(w); assert w.Write() == 1
write('_zlib.vtu', lambda w: w.SetEncodeAppendedData(0))
write('_base64.vtu', lambda w: None)
write('_inline.vtu', lambda w: w.SetDataModeToBinary())" "$w/kuhn.vtu" "$w/kuhn"
for v in zlib base64 inline; do
    { printf '\x06'; cat "$w/kuhn_$v.vtu"; } >"$out/import/bounded_$v.vtu"
done
for f in cells.msh:0 cells.msh:5 cells.vtu:2 cells.vtu:6; do
    { printf "\\x0${f#*:}"; cat "$w/${f%:*}"; } >"$out/import/data_${f%.*}_${f#*:}"
done
{ printf '\x01'; cat "$w/one.mesh"; } >"$out/import/ascii.mesh"
{ printf '\x02'; cat "$w/one.vtu"; } >"$out/import/raw.vtu"
{ printf '\x06'; cat "$w/one.vtu"; } >"$out/import/bounded.vtu"
{ printf '\x03'; printf '# vtk DataFile Version 5.1\nlegacy\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 double\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 2 4\nOFFSETS vtktypeint64\n0 4\nCONNECTIVITY vtktypeint64\n0 1 2 3\nCELL_TYPES 1\n10\nCELL_DATA 1\nSCALARS region int 1\nLOOKUP_TABLE default\n3\nPOINT_DATA 4\nSCALARS f double\nLOOKUP_TABLE default\n0 1 2 3\n'; } >"$out/import/legacy51.vtk"
{ printf '\x03'; printf '# vtk DataFile Version 4.2\nlegacy\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\nPOINT_DATA 4\nFIELD FieldData 1\nlevel 1 4 int\n0 0 1 2\n'; } >"$out/import/legacy42.vtk"
{ printf '\x04# a comment\n4 3 1 1\n1 0 0 0 5 0\n2 1 0 0 6 0\n3 0 1 0 7 0\n4 0 0 1 8 1\n\0'
  printf '1 4 1\n1 1 2 3 4 9\n\0'; printf '1 1\n1 1 2 3 4\n'; } >"$out/import/tetgen"
{ printf '\x00'; printf '$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 4 1 4\n3 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n$EndNodes\n$Elements\n1 1 1 1\n3 1 4 1\n1 1 2 3 4\n$EndElements\n'; } >"$out/import/ascii.msh"
{ printf '\x00'; printf '$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n$Elements\n1\n1 4 2 0 1 1 2 3 4\n$EndElements\n'; } >"$out/import/v22.msh"
# Physical groups and names, a tagged triangle and point data.
{ printf '\x00'; printf '$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n2 5 "wall"\n3 7 "solid"\n$EndPhysicalNames\n'
  printf '$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n$Elements\n2\n1 2 2 5 1 1 2 3\n2 4 2 7 1 1 2 3 4\n$EndElements\n'
  printf '$NodeData\n1\n"f"\n1\n0.0\n3\n0\n1\n4\n1 0.5\n2 1.5\n3 2\n4 3\n$EndNodeData\n'; } >"$out/import/tagged.msh"
i=0
for text in surface crossing:0.5 error:0.01 error:5% size deform:0.1@D surface@phi 'crossing:-1@g' 0:1 3:7 \
  12345:99999999; do
  i=$((i + 1))
  case $text in
    [0-9]*) { printf '\x01'; printf '%s' "$text"; } >"$out/options/$i" ;;
    *) { printf '\x00'; printf '%s' "$text"; } >"$out/options/$i" ;;
  esac
done
# A tetrahedron's surface. The surface reader's format byte: 0 .stl, 1 .obj, 2 .ply (fuzz_surface.cpp).
{ printf '\x00'; printf 'solid t\n'
  for f in "0 0 0|0 1 0|1 0 0" "0 0 0|1 0 0|0 0 1" "0 0 0|0 0 1|0 1 0" "1 0 0|0 1 0|0 0 1"; do
    printf 'facet normal 0 0 0\nouter loop\n'
    IFS='|' read -r a b c <<<"$f"
    printf 'vertex %s\nvertex %s\nvertex %s\n' "$a" "$b" "$c"
    printf 'endloop\nendfacet\n'
  done
  printf 'endsolid t\n'; } >"$out/surface/ascii.stl"
{ printf '\x00'; head -c 80 /dev/zero; printf '\x01\x00\x00\x00'; head -c 12 /dev/zero
  printf '\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00'
  printf '\x00\x00\x80\x3f\x00\x00\x00\x00\x00\x00\x00\x00'
  printf '\x00\x00\x00\x00\x00\x00\x80\x3f\x00\x00\x00\x00\x00\x00'; } >"$out/surface/binary.stl"
{ printf '\x01'; printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2/1 3/1 4/1\n'; } \
  >"$out/surface/tet.obj"
{ printf '\x02'; printf 'ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n'
  printf 'property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n'
  printf '0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n'; } >"$out/surface/ascii.ply"
{ printf '\x02'; printf 'ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n'
  printf 'property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n'
  head -c 12 /dev/zero; printf '\x00\x00\x80\x3f'; head -c 8 /dev/zero; printf '\x00\x00\x00\x00\x00\x00\x80\x3f'
  head -c 4 /dev/zero; head -c 8 /dev/zero; printf '\x00\x00\x80\x3f'
  printf '\x03\x00\x00\x00\x00\x01\x00\x00\x00\x02\x00\x00\x00'; } >"$out/surface/binary.ply"
"$tetstream" grid sphere --radius 0.3 --voxel 0.1 -o "$out/vdb/sphere.vdb" >/dev/null
"$tetstream" grid box --min 0 0 0 --max 0.5 0.4 0.3 --voxel 0.1 --half-width 2 --name box -o "$out/vdb/box.vdb" >/dev/null
rm -rf "$w"
