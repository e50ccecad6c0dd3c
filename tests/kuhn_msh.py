"""A large binary Gmsh MSH 4.1 mesh, written fast, for the bounded-memory
import's test (tests/stream_import_bounded.cpp); run with /usr/bin/python3
(Debian's numpy).

    kuhn_msh.py N OUT.msh [--data]

writes the unit cube cut into N^3 cells of six tetrahedra each (Kuhn's
subdivision, every tetrahedron along the cell's main diagonal), as Gmsh
writes a mesh: $Entities with two volumes, x < 1/2 (physical 1) and the
rest (physical 2), and a surface, the face x = 0 (physical 3), its
triangles tagged; nodes numbered from 1 in x-fastest order, in one block;
half the tetrahedra negatively oriented, as some writers give them. With
--data, point and element data as export writes them, and more: $NodeData
"level" (the node's x cell modulo 3), "f" (x + 2y, a scalar), "u" (a
vector, (x, y, z) times 10), a second time step of "f" (to be skipped),
$ElementData "element" (each element tag times 10, plus 7), and cell data:
$ElementData "pressure" (the tag over 3, every second element), "stress"
(a vector: the tag, its negative, its square) and a second time step of
"pressure" (to be skipped).
"""
import struct
import sys

import numpy as np

# The six tetrahedra of a cell as corner numbers (bit 0: x, 1: y, 2: z),
# each through corners 0 and 7.
KUHN = [(0, 1, 3, 7), (0, 1, 5, 7), (0, 2, 3, 7), (0, 2, 6, 7), (0, 4, 5, 7), (0, 4, 6, 7)]


def entities():
    out = struct.pack("<4Q", 0, 0, 1, 2)
    out += struct.pack("<i6dQiQi", 1, 0, 0, 0, 0, 1, 1, 1, 3, 1, 1)  # surface 1: physical 3
    for tag, x0, x1 in ((1, 0.0, 0.5), (2, 0.5, 1.0)):
        out += struct.pack("<i6dQiQi", tag, x0, 0, 0, x1, 1, 1, 1, tag, 1, 1)  # volume: physical = tag
    return out


def element_block(dim, entity, kind, first_tag, nodes):
    tags = np.arange(first_tag, first_tag + len(nodes), dtype="<u8")[:, None]
    return struct.pack("<iiiQ", dim, entity, kind, len(nodes)) + np.hstack([tags, nodes]).astype("<u8").tobytes()


def node_data(name, tags, values):
    """A binary $NodeData section: int tags, then the values of each node."""
    components = values.shape[1]
    head = f'$NodeData\n1\n"{name}"\n1\n0.0\n3\n0\n{components}\n{len(tags)}\n'.encode()
    rows = np.zeros(len(tags), dtype=[("tag", "<i4"), ("v", "<f8", (components,))])
    rows["tag"], rows["v"] = tags, values
    return head + rows.tobytes() + b"\n$EndNodeData\n"


def element_data(tags, values, name="element"):
    """A binary $ElementData section: int tags, then the values of each element."""
    components = values.shape[1] if values.ndim == 2 else 1
    head = f'$ElementData\n1\n"{name}"\n1\n0.0\n3\n0\n{components}\n{len(tags)}\n'.encode()
    rows = np.zeros(len(tags), dtype=[("tag", "<i4"), ("v", "<f8", (components,))] if components > 1
                    else [("tag", "<i4"), ("v", "<f8")])
    rows["tag"], rows["v"] = tags, values
    return head + rows.tobytes() + b"\n$EndElementData\n"


def main(n, path, data=False):
    n1 = n + 1
    g = np.arange(n1, dtype=np.float64) / n
    z, y, x = np.meshgrid(g, g, g, indexing="ij")
    points = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)

    def node(i, j, k):  # 1-based tags, x fastest
        return 1 + i + n1 * (j + n1 * k)

    k, j, i = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    i, j, k = i.ravel(), j.ravel(), k.ravel()
    corners = [node(i + (c & 1), j + (c >> 1 & 1), k + (c >> 2 & 1)) for c in range(8)]
    tets = np.concatenate([np.stack([corners[c] for c in t], axis=1) for t in KUHN])
    left = np.concatenate([i < n // 2 for _ in KUHN])
    # The face x = 0: two triangles a cell face, as the tetrahedra cut it.
    fj, fk = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    fj, fk = fj.ravel(), fk.ravel()
    a, b, c, d = node(0, fj, fk), node(0, fj + 1, fk), node(0, fj, fk + 1), node(0, fj + 1, fk + 1)
    triangles = np.concatenate([np.stack([a, b, d], axis=1), np.stack([a, c, d], axis=1)])

    with open(path, "wb") as f:
        f.write(b"$MeshFormat\n4.1 1 8\n" + struct.pack("<i", 1) + b"\n$EndMeshFormat\n")
        f.write(b'$PhysicalNames\n3\n2 3 "inlet"\n3 1 "left"\n3 2 "right"\n$EndPhysicalNames\n')
        f.write(b"$Entities\n" + entities() + b"\n$EndEntities\n")
        count = len(points)
        f.write(b"$Nodes\n" + struct.pack("<4Q", 1, count, 1, count) + struct.pack("<iiiQ", 3, 1, 0, count))
        f.write(np.arange(1, count + 1, dtype="<u8").tobytes() + points.astype("<f8").tobytes())
        f.write(b"\n$EndNodes\n")
        blocks = [(2, 1, 2, triangles), (3, 1, 4, tets[left]), (3, 2, 4, tets[~left])]
        elements = sum(len(b[3]) for b in blocks)
        f.write(b"$Elements\n" + struct.pack("<4Q", len(blocks), elements, 1, elements))
        first = 1
        for dim, entity, kind, nodes in blocks:
            f.write(element_block(dim, entity, kind, first, nodes))
            first += len(nodes)
        f.write(b"\n$EndElements\n")
        if data:
            tags = np.arange(1, count + 1)
            cell = np.rint(points[:, 0] * n).astype(np.int64)
            f.write(node_data("level", tags, (cell % 3).astype(np.float64)[:, None]))
            f.write(node_data("f", tags, (points[:, 0] + 2 * points[:, 1])[:, None]))
            f.write(node_data("u", tags, 10 * points))
            f.write(node_data("f", tags, np.zeros((count, 1))))
            elements = np.arange(1, first)
            f.write(element_data(elements, 10.0 * elements + 7))
            f.write(element_data(elements[::2], elements[::2] / 3.0, "pressure"))
            e = elements.astype(np.float64)
            f.write(element_data(elements, np.stack([e, -e, e * e], axis=1), "stress"))
            f.write(element_data(elements, np.zeros(len(elements)), "pressure"))


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2], "--data" in sys.argv[3:])
