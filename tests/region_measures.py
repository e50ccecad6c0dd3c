"""Each region's volume and each tagged surface's area of a mesh, as meshio
reads it, or VTK's vtkHDFReader for a .vtkhdf (tests/stream_tags.cpp runs
this with /usr/bin/python3, which sees Debian's python3-meshio, python3-vtk9
and numpy).

    region_measures.py MESH

prints a line for each: "volume TAG V", "area TAG A", "entity TAG V",
"name TAG DIMENSION NAME", then "tetrahedra N" and "triangles N" (floats
to 17 digits). A cell's tag is its Gmsh physical group (gmsh:physical),
MEDIT reference (medit:ref) or tetstream's `region` array, whichever the
file has; a tetrahedron's entity its Gmsh elementary entity
(gmsh:geometrical: a .msh's, or the cell array of that name), where the
file has one.
"""
import sys

import meshio
import numpy as np

TAG_ARRAYS = ("gmsh:physical", "medit:ref", "region")
ENTITY_ARRAY = "gmsh:geometrical"


def tag_array(mesh, block):
    for name in TAG_ARRAYS:
        if name in mesh.cell_data:
            return np.asarray(mesh.cell_data[name][block], dtype=np.int64).reshape(-1)
    return np.zeros(len(mesh.cells[block].data), dtype=np.int64)


def add(measures, tags, values):
    for tag in np.unique(tags):
        key = str(int(tag))
        measures[key] = measures.get(key, 0.0) + float(np.sum(values[tags == tag]))


class Cells:
    """A block of cells as meshio gives them: .type and .data."""

    def __init__(self, kind, data):
        self.type, self.data = kind, data


class VtkHdfMesh:
    """The mesh of a .vtkhdf as VTK reads it, in meshio's terms: points,
    cells a block per cell type, cell_data["region"] a block each."""

    def __init__(self, path):
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkIOHDF import vtkHDFReader

        reader = vtkHDFReader()
        reader.SetFileName(path)
        reader.Update()
        grid = reader.GetOutput()
        self.points = vtk_to_numpy(grid.GetPoints().GetData())
        offsets = vtk_to_numpy(grid.GetCells().GetOffsetsArray())
        connectivity = vtk_to_numpy(grid.GetCells().GetConnectivityArray())
        types = vtk_to_numpy(grid.GetCellTypesArray())
        arrays = {}
        for name in ("region", ENTITY_ARRAY):
            array = grid.GetCellData().GetArray(name)
            if array:
                arrays[name] = vtk_to_numpy(array)
        arrays.setdefault("region", np.zeros(len(types), dtype=np.int64))
        self.cells, self.cell_data = [], {name: [] for name in arrays}
        for vtk_type, kind, corners in ((10, "tetra", 4), (5, "triangle", 3)):
            chosen = np.nonzero(types == vtk_type)[0]
            start = offsets[chosen]
            data = connectivity[start[:, None] + np.arange(corners)[None, :]]
            self.cells.append(Cells(kind, data))
            for name, values in arrays.items():
                self.cell_data[name].append(values[chosen])
        self.field_data = {}


def main(path):
    mesh = VtkHdfMesh(path) if path.endswith(".vtkhdf") else meshio.read(path)
    points = np.asarray(mesh.points, dtype=np.float64)
    volumes, areas, entities = {}, {}, {}
    tets = triangles = 0
    for block, cells in enumerate(mesh.cells):
        corners = points[np.asarray(cells.data, dtype=np.int64)]
        tags = tag_array(mesh, block)
        if cells.type == "tetra":
            edges = corners[:, 1:, :] - corners[:, :1, :]
            volume = np.abs(np.linalg.det(edges)) / 6.0
            add(volumes, tags, volume)
            if ENTITY_ARRAY in mesh.cell_data:
                add(entities, np.asarray(mesh.cell_data[ENTITY_ARRAY][block]).reshape(-1), volume)
            tets += len(cells.data)
        elif cells.type == "triangle":
            normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
            add(areas, tags, np.linalg.norm(normal, axis=1) / 2.0)
            triangles += len(cells.data)
    for kind, measures in (("volume", volumes), ("area", areas), ("entity", entities)):
        for tag, value in sorted(measures.items()):
            print(kind, tag, repr(value))
    for name, v in sorted(getattr(mesh, "field_data", {}).items()):
        print("name", int(v[0]), int(v[1]), name)
    print("tetrahedra", tets)
    print("triangles", triangles)


if __name__ == "__main__":
    main(sys.argv[1])
