// tetstream — the data type of one tetrahedron subdivision template.
// See tet_templates.h for what the table means and where it comes from.
#pragma once

#include <array>
#include <cstdint>

namespace tetstream {

/// Marks a child edge that is an (unsplit) edge of the parent: its decision
/// is already known to be "no split".
inline constexpr std::uint8_t kParentEdge = 31;

/// Most children a template has (configuration 6).
inline constexpr int kMaxTetChildren = 8;
/// Most edges a template creates (configuration 6: 12 half edges, 12 face
/// edges, 1 octahedron diagonal).
inline constexpr int kMaxNewEdges = 25;

struct TetSplitTemplate {
    std::uint8_t child_count = 0;
    /// Children in tet-local points (0..3 corners, 4+e midpoints), positive.
    std::array<std::array<std::uint8_t, 4>, kMaxTetChildren> children{};
    /// Edges the children have that the parent does not, as local point
    /// pairs: each one needs a split decision.
    std::uint8_t new_edge_count = 0;
    std::array<std::array<std::uint8_t, 2>, kMaxNewEdges> new_edges{};
    /// child_edge[c][k]: the index in new_edges of child c's edge k
    /// (kTetEdgeCorners order), or kParentEdge.
    std::array<std::array<std::uint8_t, 6>, kMaxTetChildren> child_edge{};
};

/// kTetTemplateIndex[mask][slot]:
inline constexpr std::int16_t kNoSuchCase = -1;    ///< slot has a bit on a face without two split edges
inline constexpr std::int16_t kUnrealisable = -2;  ///< no Steiner-free subdivision (twisted prism)

}  // namespace tetstream
