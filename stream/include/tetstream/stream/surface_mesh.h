// tetstream — triangle surfaces read from STL, OBJ and PLY files, the
// input of `tetstream grid from-mesh` (a level set is the signed distance
// to such a surface, so it must be closed).
//
// Plain data: the points and the triangles over them. The readers check
// every count against the file's size before allocating by it, every index
// against the points there, and every number in full (no silent prefix);
// a bad file is a FormatError naming it and the line (text) or byte
// (binary), with any quoted text escaped.
//
// Thread safety: pure functions.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace tetstream {

struct SurfaceMesh {
    std::vector<std::array<float, 3>> points;
    std::vector<std::array<std::uint32_t, 3>> triangles;
};

/// By extension, case-insensitive: .stl (ASCII or binary; equal corners
/// are welded into one point), .obj (polygons fanned into triangles), .ply
/// (ASCII or binary little-endian; other elements and properties skipped).
SurfaceMesh read_surface(const std::string& path);

/// The edges that do not bound exactly two triangles (triangles with a
/// repeated corner bound nothing). Both zero for a closed surface.
struct SurfaceEdges {
    std::uint64_t open = 0;          ///< bound one triangle
    std::uint64_t non_manifold = 0;  ///< bound three or more
    std::array<std::uint32_t, 2> first_open{};  ///< an open edge's points, when open > 0
};
SurfaceEdges count_unpaired_edges(const SurfaceMesh& surface);

}  // namespace tetstream
