#!/usr/bin/python3
"""Whether two exported meshes hold the same leaves, whatever their numbering.

    /usr/bin/python3 bench/same_leaves.py A.vtu B.vtu

Each tetrahedron becomes its four corners' coordinates, sorted; the
tetrahedra are sorted; the two arrays must be equal bit for bit. Shows that a
change of layout (pieces, chunks, point numbering) kept the leaves
(docs/benchmarks.md, work blocks). Needs Debian's python3-meshio and numpy.
Exit status 0 when identical, 1 when not.
"""
import sys

import meshio
import numpy as np


def canonical(path):
    mesh = meshio.read(path)
    corners = mesh.points[mesh.cells_dict["tetra"]]  # (n, 4, 3)
    n = len(corners)
    as_bytes = corners.view(np.dtype((np.void, 24))).reshape(n, 4)
    corners = np.take_along_axis(corners, np.argsort(as_bytes, axis=1)[:, :, None], axis=1).reshape(n, 12)
    return corners[np.lexsort(corners.T[::-1])]


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: same_leaves.py A.vtu B.vtu")
    a, b = canonical(sys.argv[1]), canonical(sys.argv[2])
    same = a.shape == b.shape and np.array_equal(a, b)
    print(f"{len(a)} and {len(b)} tetrahedra: {'identical' if same else 'DIFFERENT'}")
    sys.exit(0 if same else 1)


if __name__ == "__main__":
    main()
