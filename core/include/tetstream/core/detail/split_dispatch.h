// tetstream — the engine's dispatch tables: for each split pattern, the
// faces whose diagonal the edge order decides, the children's split masks
// as bit words, the shapes compiled with fixed counts, and the choice of a
// template (face diagonals, octahedron diagonal) for a split. Constant
// tables, computed and checked at compile time from tet_templates.h; shared
// by every traversal (depth_first.h).
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <string>

#include "tetstream/core/edge_order.h"
#include "tetstream/core/refine_limits.h"
#include "tetstream/core/tet_templates.h"
#include "tetstream/core/topology.h"
#include "tetstream/core/triangle_templates.h"
#include "tetstream/core/vertex.h"

namespace tetstream::detail {

/// For each split mask, the faces with exactly two split edges and those two
/// edges in kTetFaceEdges order: the faces whose diagonal the order decides.
struct MaskFaces {
    std::uint8_t count = 0;
    std::array<std::array<std::uint8_t, 3>, 4> face_first_second{};
};

constexpr std::array<MaskFaces, 64> make_mask_faces() {
    std::array<MaskFaces, 64> table{};
    for (unsigned mask = 0; mask < 64; ++mask)
        for (std::uint8_t f = 0; f < 4; ++f) {
            std::uint8_t split[3] = {0, 0, 0};
            int n = 0;
            for (int k = 0; k < 3; ++k)
                if (mask >> kTetFaceEdges[f][k] & 1u) split[n++] = kTetFaceEdges[f][k];
            if (n == 2) table[mask].face_first_second[table[mask].count++] = {f, split[0], split[1]};
        }
    return table;
}

inline constexpr auto kMaskFaces = make_mask_faces();

/// kTetChildMaskBits[template][i]: byte c has bit k set iff child c's edge k
/// is the template's new edge i. The split masks of all children are then
/// the OR of these words over the new edges that split, one word per split
/// edge instead of six lookups per child.
constexpr std::array<std::array<std::uint64_t, kMaxNewEdges>, kTetTemplateCount> make_tet_child_mask_bits() {
    std::array<std::array<std::uint64_t, kMaxNewEdges>, kTetTemplateCount> table{};
    for (int t = 0; t < kTetTemplateCount; ++t)
        for (int c = 0; c < kTetTemplates[t].child_count; ++c)
            for (int k = 0; k < 6; ++k)
                if (kTetTemplates[t].child_edge[c][k] != kParentEdge)
                    table[t][kTetTemplates[t].child_edge[c][k]] |= std::uint64_t(1) << (8 * c + k);
    return table;
}
inline constexpr auto kTetChildMaskBits = make_tet_child_mask_bits();

/// The same for the triangle plans, kTriChildMaskBits[mask][longer][i].
constexpr std::array<std::array<std::array<std::uint32_t, kMaxTriNewEdges>, 3>, 8> make_tri_child_mask_bits() {
    std::array<std::array<std::array<std::uint32_t, kMaxTriNewEdges>, 3>, 8> table{};
    for (int m = 0; m < 8; ++m)
        for (int l = 0; l < 3; ++l) {
            const TriSplitPlan& plan = kTriPlans[m][l];
            for (int c = 0; c < plan.split.child_count; ++c)
                for (int k = 0; k < 3; ++k)
                    if (plan.child_edge[c][k] != kTriParentEdge)
                        table[m][l][plan.child_edge[c][k]] |= std::uint32_t(1) << (8 * c + k);
        }
    return table;
}
inline constexpr auto kTriChildMaskBits = make_tri_child_mask_bits();

/// A bisection (one split edge) creates its two half edges and the two edges
/// from the midpoint to the opposite corners, and has two children: the
/// engine's bisection path relies on these counts, checked here on the table.
inline constexpr int kBisectionNewEdges = 4;
constexpr bool bisection_counts_hold() {
    for (int e = 0; e < 6; ++e) {
        const std::int16_t index = kTetTemplateIndex[1u << e][0];
        if (index < 0 || kTetTemplates[index].new_edge_count != kBisectionNewEdges ||
            kTetTemplates[index].child_count != 2)
            return false;
    }
    return true;
}
static_assert(bisection_counts_hold());

/// The new edges of the bisection of edge e, as an edge list: edge k joins
/// corner k to the midpoint (local point 4 + e). Its endpoints are then
/// known without reading the template, which takes two dependent loads off
/// the path from a popped frame to its first decision.
struct BisectionEdges {
    std::uint8_t midpoint;
    constexpr std::array<std::uint8_t, 2> operator[](int k) const { return {static_cast<std::uint8_t>(k), midpoint}; }
};

/// The bisection templates list their new edges in that order.
constexpr bool bisection_edges_hold() {
    for (int e = 0; e < 6; ++e) {
        const TetSplitTemplate& t = kTetTemplates[kTetTemplateIndex[1u << e][0]];
        const BisectionEdges edges{static_cast<std::uint8_t>(4 + e)};
        for (int k = 0; k < kBisectionNewEdges; ++k)
            if (t.new_edges[k] != edges[k]) return false;
    }
    return true;
}
static_assert(bisection_edges_hold());

/// The other shapes the engine compiles with fixed counts: every template
/// with `new_edges` new edges has `children` children.
constexpr bool shape_counts_hold(int new_edges, int children) {
    bool seen = false;
    for (int t = 0; t < kTetTemplateCount; ++t)
        if (kTetTemplates[t].new_edge_count == new_edges) {
            if (kTetTemplates[t].child_count != children) return false;
            seen = true;
        }
    return seen;
}
static_assert(shape_counts_hold(8, 3) && shape_counts_hold(12, 4) && shape_counts_hold(17, 6) &&
              shape_counts_hold(21, 7) && shape_counts_hold(25, 8));

/// What the engine's dispatch needs to know of a split mask before the
/// diagonals are chosen: its shape when every template of the mask has the
/// same counts and the same number of faces with two split edges.
enum class MaskShape : std::uint8_t {
    other,          ///< counts vary with the mask or the diagonals: generic path
    bisection,      ///< one split edge: 4 new edges, 2 children, no face to decide
    adjacent_pair,  ///< two split edges sharing a corner: 8 new edges, 3 children, 1 face
    five,           ///< five split edges (configuration 5): 21 new edges, 7 children, 2 faces
    octahedron,     ///< all six (configuration 6): 25 new edges, 8 children, the diagonal
};

/// True iff every template of `mask` has `new_edges` new edges.
constexpr bool mask_has_counts(unsigned mask, int new_edges) {
    bool seen = false;
    for (int slot = 0; slot < 16; ++slot) {
        const std::int16_t index = kTetTemplateIndex[mask][slot];
        if (index < 0) continue;
        if (kTetTemplates[index].new_edge_count != new_edges) return false;
        seen = true;
    }
    return seen;
}

constexpr std::array<MaskShape, 64> make_mask_shapes() {
    std::array<MaskShape, 64> table{};
    for (unsigned mask = 1; mask < 64; ++mask) {
        const int faces = kMaskFaces[mask].count;
        if (std::popcount(mask) == 1 && mask_has_counts(mask, kBisectionNewEdges) && faces == 0)
            table[mask] = MaskShape::bisection;
        else if (mask_has_counts(mask, 8) && faces == 1)
            table[mask] = MaskShape::adjacent_pair;
        else if (mask_has_counts(mask, 21) && faces == 2)
            table[mask] = MaskShape::five;
        else if (mask == 63 && mask_has_counts(mask, 25))
            table[mask] = MaskShape::octahedron;
    }
    return table;
}
inline constexpr auto kMaskShape = make_mask_shapes();

/// Every mask of those shapes is covered: six bisections, twelve adjacent
/// pairs (two edges of one face), six fives, one octahedron.
constexpr bool mask_shapes_cover() {
    int n[5] = {};
    for (unsigned mask = 1; mask < 64; ++mask)
        ++n[static_cast<int>(kMaskShape[mask])];
    return n[1] == 6 && n[2] == 12 && n[3] == 6 && n[4] == 1;
}
static_assert(mask_shapes_cover());

/// Strict "edge (a, b) is shorter than edge (c, d)", computing keys only on a
/// length tie.
inline bool edge_shorter(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
    const double ab2 = squared_length(a, b), cd2 = squared_length(c, d);
    // Ties are rare (equal lengths); the comparison itself is a coin toss,
    // so it is returned as a value, not branched on.
    if (ab2 == cd2) [[unlikely]]
        return shorter(edge_rank(a, b), edge_rank(c, d));
    return ab2 < cd2;
}

/// The slot (face-diagonal bits) of split mask `mask` for the points at[]
/// of a frame: bit f set when the second split edge of face f (kMaskFaces)
/// is the longer one. kFaces is the mask's number of faces with two split
/// edges when the caller knows it at compile time, -1 otherwise.
template <int kFaces>
[[gnu::always_inline]] inline unsigned face_slot(const Vertex* const* at, unsigned mask) {
    const MaskFaces& faces = kMaskFaces[mask];
    const int count = kFaces >= 0 ? kFaces : faces.count;
    unsigned slot = 0;
    for (int i = 0; i < count; ++i) {
        const auto& fs = faces.face_first_second[i];
        const auto& e1 = kTetEdgeCorners[fs[1]];
        const auto& e2 = kTetEdgeCorners[fs[2]];
        // A coin toss to a branch predictor: ORed in.
        slot |= static_cast<unsigned>(edge_shorter(*at[e1[0]], *at[e1[1]], *at[e2[0]], *at[e2[1]])) << fs[0];
    }
    return slot;
}

/// The template for a split mask and slot; every pair a strict order can
/// produce has one, so the throw is an invariant check.
[[gnu::always_inline]] inline std::int16_t template_index(unsigned mask, unsigned slot) {
    const std::int16_t index = kTetTemplateIndex[mask][slot];
    if (index < 0)
        throw RefineError("no subdivision template for split mask " + std::to_string(mask) + " slot " +
                          std::to_string(slot));
    return index;
}

/// Calls split.template apply<kNewEdges, kChildren>(frame, index, new_edges)
/// (or apply_template<kNewEdges, kChildren>(frame, index), the new edges
/// those of the template) for the template of frame's split mask (frame.mask, its points at
/// frame.at): one multi-way branch on the pattern's shape (kMaskShape)
/// reaches code with the template's counts, and the number of faces whose
/// diagonal the order decides, fixed at compile time, so no loop's trip
/// count varies split to split. kNewEdges and kChildren are 0 for the
/// shapes whose counts vary with the mask or the slot. new_edges lists the
/// new edges' endpoints as local points: the template's own list, or
/// BisectionEdges.
template <class Frame, class Split>
[[gnu::always_inline]] inline void dispatch_split(const Frame& frame, OctahedronDiagonal diagonal, Split& split) {
    const Vertex* const* at = frame.at.data();
    switch (kMaskShape[frame.mask]) {
        case MaskShape::bisection:
            // No face has two split edges, so no diagonal to choose.
            split.template apply<kBisectionNewEdges, 2>(
                frame, kTetTemplateIndex[frame.mask][0],
                BisectionEdges{static_cast<std::uint8_t>(4 + std::countr_zero(frame.mask))});
            break;
        case MaskShape::adjacent_pair:
            split.template apply_template<8, 3>(frame, template_index(frame.mask, face_slot<1>(at, frame.mask)));
            break;
        case MaskShape::five:
            split.template apply_template<21, 7>(frame, template_index(frame.mask, face_slot<2>(at, frame.mask)));
            break;
        case MaskShape::octahedron: {
            unsigned slot = 0;
            if (diagonal == OctahedronDiagonal::shortest)
                for (unsigned d = 1; d < 3; ++d)
                    slot = edge_shorter(*at[4 + d], *at[9 - d], *at[4 + slot], *at[9 - slot]) ? d : slot;
            split.template apply_template<25, 8>(frame, template_index(frame.mask, slot));
            break;
        }
        default: {
            // 12, 13 and 17 new edges (three or four split edges) and 9
            // (two opposite ones).
            const std::int16_t index = template_index(frame.mask, face_slot<-1>(at, frame.mask));
            switch (kTetTemplates[index].new_edge_count) {
                case 12:
                    split.template apply_template<12, 4>(frame, index);
                    break;
                case 17:
                    split.template apply_template<17, 6>(frame, index);
                    break;
                default:
                    split.template apply_template<0, 0>(frame, index);
            }
        }
    }
}

}  // namespace tetstream::detail
