// Tests of core/triangle_templates.h: the triangle rule of paper §2.
#include <catch2/catch.hpp>
#include <set>

#include "tetstream/core/triangle_templates.h"

using namespace tetstream;

TEST_CASE("triangle_templates: every case tiles its triangle, counter-clockwise", "[core][triangle_templates]") {
    // Reference triangle with integer midpoints.
    const int X[6] = {0, 8, 2, 4, 1, 5}, Y[6] = {0, 2, 6, 1, 3, 4};
    auto area2 = [&](int a, int b, int c) { return (X[b] - X[a]) * (Y[c] - Y[a]) - (Y[b] - Y[a]) * (X[c] - X[a]); };
    for (unsigned mask = 0; mask < 8; ++mask)
        for (int longer = 0; longer < 3; ++longer) {
            if (std::popcount(mask) == 2 && !(mask >> longer & 1u)) continue;
            const TriSplitTemplate& t = kTriTemplates[mask][longer];
            CHECK(t.child_count == (std::popcount(mask) == 3 ? 4 : std::popcount(mask) + 1));
            int sum = 0;
            std::multiset<std::pair<int, int>> directed;
            for (int c = 0; c < t.child_count; ++c) {
                const auto& ch = t.children[c];
                REQUIRE(area2(ch[0], ch[1], ch[2]) > 0);
                sum += area2(ch[0], ch[1], ch[2]);
                for (int k = 0; k < 3; ++k) {
                    REQUIRE((ch[k] < 3 || (mask >> (ch[k] - 3) & 1u)));  // only split midpoints
                    directed.insert({ch[k], ch[(k + 1) % 3]});
                }
            }
            CHECK(sum == area2(0, 1, 2));
            // Interior edges appear once in each direction.
            for (const auto& [p, q] : directed) {
                const bool boundary = directed.count({q, p}) == 0;
                if (!boundary) CHECK(directed.count({p, q}) == 1);
            }
            if (std::popcount(mask) == 2) {
                // The quadrilateral is cut from the midpoint of the longer edge to the opposite corner.
                const int opposite = 3 - kTriEdgeCorners[longer][0] - kTriEdgeCorners[longer][1];
                const int m = 3 + longer;
                CHECK((directed.count({m, opposite}) + directed.count({opposite, m})) == 2);
            }
        }
}

TEST_CASE("triangle_templates: plans list each new edge once and map every child edge", "[core][triangle_templates]") {
    for (unsigned mask = 0; mask < 8; ++mask)
        for (int longer = 0; longer < 3; ++longer) {
            const TriSplitPlan& p = kTriPlans[mask][longer];
            for (int c = 0; c < p.split.child_count; ++c)
                for (int k = 0; k < 3; ++k) {
                    const int a = p.split.children[c][kTriEdgeCorners[k][0]],
                              b = p.split.children[c][kTriEdgeCorners[k][1]];
                    if (a < 3 && b < 3) {
                        CHECK(p.child_edge[c][k] == kTriParentEdge);
                    } else {
                        REQUIRE(p.child_edge[c][k] < p.new_edge_count);
                        const auto& e = p.new_edges[p.child_edge[c][k]];
                        CHECK(((e[0] == a && e[1] == b) || (e[0] == b && e[1] == a)));
                    }
                }
        }
}
