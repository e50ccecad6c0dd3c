"""A Gmsh mesh as TetGen's .node, .ele and .face, for tests/stream_tags.cpp;
run with /usr/bin/python3 (Debian's meshio, numpy).

    tetgen_files.py IN.msh STEM

writes STEM.node (points numbered from 1, after a comment line; one point
attribute, x + 2 y, and a boundary marker column), STEM.ele (every
tetrahedron, its Gmsh physical volume as the region attribute) and
STEM.face (the triangles, their physical surface as the boundary marker),
as TetGen writes them with -A and -f.
"""
import sys

import meshio
import numpy as np


def main(source, stem):
    mesh = meshio.read(source)
    points = np.asarray(mesh.points, dtype=np.float64)
    physical = mesh.cell_data["gmsh:physical"]
    tets = [(b.data, physical[i]) for i, b in enumerate(mesh.cells) if b.type == "tetra"]
    triangles = [(b.data, physical[i]) for i, b in enumerate(mesh.cells) if b.type == "triangle"]
    with open(stem + ".node", "w") as f:
        f.write("# points: number, x, y, z, one attribute, a boundary marker\n")
        f.write(f"{len(points)} 3 1 1\n")
        for i, p in enumerate(points):
            f.write(f"{i + 1}  {p[0]!r} {p[1]!r} {p[2]!r}  {p[0] + 2 * p[1]!r} 0\n")
    write_cells(stem + ".ele", f"{sum(len(d) for d, _ in tets)} 4 1", tets, lambda tag: f"{float(tag)}  # region")
    write_cells(stem + ".face", f"{sum(len(d) for d, _ in triangles)} 1", triangles, lambda tag: str(int(tag)))


def write_cells(path, head, blocks, tag_text):
    """Cells numbered from 1, their corners from 1, then tag_text(tag)."""
    with open(path, "w") as f:
        f.write(head + "\n")
        n = 0
        for data, tags in blocks:
            for corners, tag in zip(data, tags):
                n += 1
                f.write(f"{n} {' '.join(str(int(c) + 1) for c in corners)} {tag_text(tag)}\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
