// tetstream — local numbering of triangles and tetrahedra.
//
// Constant tables, shared by the templates, the generator and the engine.
//
// Tetrahedron (v0, v1, v2, v3), positive: orient3d(v0, v1, v2, v3) > 0.
//   edge e : 0=(0,1) 1=(0,2) 2=(0,3) 3=(1,2) 4=(1,3) 5=(2,3)
//   local point 0..3 is a corner, local point 4+e the midpoint of edge e.
//   face f is opposite corner f; kTetFaceCorners lists it counter-clockwise
//   seen from outside (outward normal).
// Triangle (v0, v1, v2), counter-clockwise:
//   edge e : 0=(0,1) 1=(0,2) 2=(1,2); local point 3+e the midpoint of edge e.
#pragma once

#include <array>
#include <cstdint>

namespace tetstream {

inline constexpr std::array<std::array<std::uint8_t, 2>, 6> kTetEdgeCorners{
    {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}}};

inline constexpr std::array<std::array<std::uint8_t, 3>, 4> kTetFaceCorners{
    {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}}};

/// The three tet edges of face f, in the order of the face's own triangle
/// edges (0,1) (0,2) (1,2) of kTetFaceCorners[f].
inline constexpr std::array<std::array<std::uint8_t, 3>, 4> kTetFaceEdges{{{3, 4, 5}, {2, 1, 5}, {0, 2, 4}, {1, 0, 3}}};

inline constexpr std::array<std::array<std::uint8_t, 2>, 3> kTriEdgeCorners{{{0, 1}, {0, 2}, {1, 2}}};

/// Tet edge joining corners i and j (i != j).
constexpr int tet_edge_of(int i, int j) {
    for (int e = 0; e < 6; ++e) {
        const int a = kTetEdgeCorners[e][0], b = kTetEdgeCorners[e][1];
        if ((a == i && b == j) || (a == j && b == i)) return e;
    }
    return -1;
}

/// Bit mask of the edges of face f.
constexpr std::uint8_t tet_face_edge_mask(int f) {
    return static_cast<std::uint8_t>((1u << kTetFaceEdges[f][0]) | (1u << kTetFaceEdges[f][1]) |
                                     (1u << kTetFaceEdges[f][2]));
}

}  // namespace tetstream
