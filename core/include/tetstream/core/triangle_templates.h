// tetstream — triangle subdivision templates (Ruprecht & Müller 1998, §2).
//
// A triangle with k split edges becomes:
//   k = 0: itself;  k = 1: two triangles through the midpoint and the
//   opposite corner;  k = 2: a corner triangle and a quadrilateral, the
//   quadrilateral cut from the midpoint of the LONGER split edge to the
//   opposite corner (the strict edge order decides "longer");  k = 3: four
//   triangles (the three corners and the middle one).
// The rule sees only the face's own three edges, so the two tetrahedra that
// share a face triangulate it identically; tet_templates.h relies on this for
// every tetrahedron face.
//
// The table is computed at compile time from the rule above (tri_split_rule),
// not typed in; every child is oriented like its parent (checked on integer
// reference coordinates at compile time).
#pragma once

#include <array>
#include <cstdint>

#include "tetstream/core/topology.h"

namespace tetstream {

/// Children of one triangle split case, in triangle-local points (0..2
/// corners, 3+e midpoints), each counter-clockwise like the parent.
struct TriSplitTemplate {
    std::uint8_t child_count = 0;
    std::array<std::array<std::uint8_t, 3>, 4> children{};
};

/// The rule itself. `mask`: bit e set when triangle edge e is split.
/// `longer`: for masks with exactly two split edges, the triangle edge index
/// (0..2) of the longer of the two (an unsplit edge index reads as the first
/// split edge); ignored otherwise.
constexpr TriSplitTemplate tri_split_rule(unsigned mask, int longer) {
    TriSplitTemplate t;
    auto push = [&t](int a, int b, int c) {
        // Orient counter-clockwise on the reference triangle (0,0) (4,0) (0,4).
        constexpr int X[6] = {0, 4, 0, 2, 0, 2};
        constexpr int Y[6] = {0, 0, 4, 0, 2, 2};
        const int area2 = (X[b] - X[a]) * (Y[c] - Y[a]) - (Y[b] - Y[a]) * (X[c] - X[a]);
        if (area2 < 0) {
            const int s = b;
            b = c;
            c = s;
        }
        t.children[t.child_count++] = {static_cast<std::uint8_t>(a), static_cast<std::uint8_t>(b),
                                       static_cast<std::uint8_t>(c)};
    };
    const int count = static_cast<int>((mask & 1u) + ((mask >> 1) & 1u) + ((mask >> 2) & 1u));
    if (count == 0) {
        push(0, 1, 2);
    } else if (count == 1) {
        const int e = (mask & 1u) ? 0 : (mask & 2u) ? 1 : 2;
        const int p = kTriEdgeCorners[e][0], q = kTriEdgeCorners[e][1], r = 3 - p - q;
        push(p, 3 + e, r);
        push(3 + e, q, r);
    } else if (count == 2) {
        const int unsplit = (mask & 1u) == 0 ? 0 : (mask & 2u) == 0 ? 1 : 2;
        if (longer < 0 || longer > 2 || longer == unsplit) longer = unsplit == 0 ? 1 : 0;
        const int shorter_edge = 3 - unsplit - longer;
        // s: the corner both split edges share; the unsplit edge joins t and u.
        const int s = 3 - kTriEdgeCorners[unsplit][0] - kTriEdgeCorners[unsplit][1];
        const int far_of_longer =
            kTriEdgeCorners[longer][0] == s ? kTriEdgeCorners[longer][1] : kTriEdgeCorners[longer][0];
        const int far_of_shorter = 3 - s - far_of_longer;
        push(s, 3 + longer, 3 + shorter_edge);
        push(3 + longer, far_of_longer, far_of_shorter);
        push(3 + longer, far_of_shorter, 3 + shorter_edge);
    } else {
        push(0, 3, 4);
        push(3, 1, 5);
        push(4, 5, 2);
        push(3, 5, 4);
    }
    return t;
}

/// A triangle template with the edges its children add (each needs a split
/// decision) and, per child edge, the index of that decision or kTriParentEdge.
inline constexpr std::uint8_t kTriParentEdge = 31;
/// Most edges a triangle template creates (three split edges: 6 half edges
/// and 3 inner edges).
inline constexpr int kMaxTriNewEdges = 9;

struct TriSplitPlan {
    TriSplitTemplate split;
    std::uint8_t new_edge_count = 0;
    std::array<std::array<std::uint8_t, 2>, kMaxTriNewEdges> new_edges{};
    std::array<std::array<std::uint8_t, 3>, 4> child_edge{};
};

namespace detail {
constexpr TriSplitPlan make_tri_plan(const TriSplitTemplate& t) {
    TriSplitPlan plan;
    plan.split = t;
    for (int c = 0; c < t.child_count; ++c)
        for (int k = 0; k < 3; ++k) {
            std::uint8_t p = t.children[c][kTriEdgeCorners[k][0]], q = t.children[c][kTriEdgeCorners[k][1]];
            if (p > q) {
                const std::uint8_t s = p;
                p = q;
                q = s;
            }
            if (q < 3) {
                plan.child_edge[c][k] = kTriParentEdge;
                continue;
            }
            int found = -1;
            for (int i = 0; i < plan.new_edge_count; ++i)
                if (plan.new_edges[i][0] == p && plan.new_edges[i][1] == q) found = i;
            if (found < 0) {
                found = plan.new_edge_count++;
                plan.new_edges[found] = {p, q};
            }
            plan.child_edge[c][k] = static_cast<std::uint8_t>(found);
        }
    return plan;
}

constexpr std::array<std::array<TriSplitTemplate, 3>, 8> make_tri_templates() {
    std::array<std::array<TriSplitTemplate, 3>, 8> table{};
    for (unsigned mask = 0; mask < 8; ++mask)
        for (int longer = 0; longer < 3; ++longer)
            table[mask][longer] = tri_split_rule(mask, longer);
    return table;
}
}  // namespace detail

/// kTriTemplates[mask][longer]: see tri_split_rule.
inline constexpr auto kTriTemplates = detail::make_tri_templates();

namespace detail {
constexpr std::array<std::array<TriSplitPlan, 3>, 8> make_tri_plans() {
    std::array<std::array<TriSplitPlan, 3>, 8> table{};
    for (unsigned mask = 0; mask < 8; ++mask)
        for (int longer = 0; longer < 3; ++longer)
            table[mask][longer] = make_tri_plan(kTriTemplates[mask][longer]);
    return table;
}
}  // namespace detail

/// kTriPlans[mask][longer]: kTriTemplates with their new edges.
inline constexpr auto kTriPlans = detail::make_tri_plans();

}  // namespace tetstream
