"""A mesh as an ASCII .vtu with a linear vector field as point data, to the
last bit (17 significant digits: meshio's own writer prints 12), for
tests/stream_tags.cpp; run with /usr/bin/python3 (Debian's meshio, numpy).

    linear_field_vtu.py IN.msh OUT.vtu

The tetrahedra and triangles of IN, their Gmsh physical groups as the cell
array `region`, v(x) = (1.5 x - 2 y + 0.25, 3 z + 1000, -x + y + z - 7)
as the point array `v`, and for cell i the cell arrays `density`
(0.5 + i / 3) and `w` (i, -i / 7, 1000 + i / 9), as
tests/stream_tags.cpp computes them.
"""
import sys

import meshio
import numpy as np


def field(p):
    return np.stack([1.5 * p[:, 0] - 2 * p[:, 1] + 0.25, 3 * p[:, 2] + 1e3, -p[:, 0] + p[:, 1] + p[:, 2] - 7],
                    axis=1)


def numbers(values):
    return " ".join(repr(float(x)) if isinstance(x, (float, np.floating)) else str(int(x)) for x in values)


def main(source, target):
    mesh = meshio.read(source)
    points = np.asarray(mesh.points, dtype=np.float64)
    kinds = {"tetra": 10, "triangle": 5}
    blocks = [(i, b) for i, b in enumerate(mesh.cells) if b.type in kinds]
    connectivity, offsets, types, regions = [], [], [], []
    for i, block in blocks:
        for cell, region in zip(block.data, mesh.cell_data["gmsh:physical"][i]):
            connectivity.extend(int(v) for v in cell)
            offsets.append(len(connectivity))
            types.append(kinds[block.type])
            regions.append(int(region))

    def array(kind, name, values, components=1):
        return ('<DataArray type="%s" Name="%s" NumberOfComponents="%d" format="ascii">\n%s\n</DataArray>\n'
                % (kind, name, components, numbers(values)))

    with open(target, "w") as out:
        out.write('<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" '
                  'byte_order="LittleEndian">\n<UnstructuredGrid>\n')
        out.write('<Piece NumberOfPoints="%d" NumberOfCells="%d">\n' % (len(points), len(types)))
        out.write("<Points>\n" + array("Float64", "Points", points.reshape(-1), 3) + "</Points>\n")
        out.write("<Cells>\n" + array("Int64", "connectivity", connectivity) + array("Int64", "offsets", offsets)
                  + array("UInt8", "types", types) + "</Cells>\n")
        out.write("<PointData>\n" + array("Float64", "v", field(points).reshape(-1), 3) + "</PointData>\n")
        i = np.arange(len(types), dtype=np.float64)
        w = np.stack([i, -i / 7, 1e3 + i / 9], axis=1)
        out.write("<CellData>\n" + array("Int32", "region", regions) + array("Float64", "density", 0.5 + i / 3)
                  + array("Float64", "w", w.reshape(-1), 3) + "</CellData>\n")
        out.write("</Piece>\n</UnstructuredGrid>\n</VTKFile>\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
