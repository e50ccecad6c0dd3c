// Tests of core/tet_templates.h and its generator: the 64 split patterns of
// paper §3, exhaustively, under every strict order of the six edge lengths.
#include <catch2/catch.hpp>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "tetstream/core/geometry.h"
#include "tetstream/core/tet_template_generator.h"
#include "tetstream/core/tet_templates.h"
#include "tetstream/core/topology.h"
#include "tetstream/core/triangle_templates.h"

using namespace tetstream;

namespace {

using Tri = std::array<int, 3>;

// Oriented triangle as (sorted points, parity).
std::pair<Tri, bool> canonical_triangle(Tri t) {
    bool odd = false;
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2 - i; ++j)
            if (t[j] > t[j + 1]) {
                std::swap(t[j], t[j + 1]);
                odd = !odd;
            }
    return {t, odd};
}

bool on_face(int point, int f) {
    if (point < 4) return point != f;
    const auto& e = kTetEdgeCorners[point - 4];
    return e[0] != f && e[1] != f;
}

// The diagonal bits a strict order (rank per edge, larger = longer) selects.
unsigned diagonal_bits(unsigned mask, const std::array<int, 6>& rank) {
    unsigned bits = 0;
    for (int f = 0; f < 4; ++f) {
        int first = -1, second = -1;
        for (int k = 0; k < 3; ++k)
            if (mask >> kTetFaceEdges[f][k] & 1u) (first < 0 ? first : second) = kTetFaceEdges[f][k];
        if (second >= 0 && std::popcount(mask & tet_face_edge_mask(f)) == 2 && rank[second] > rank[first])
            bits |= 1u << f;
    }
    return bits;
}

// What the triangle rule prescribes on face f, in tet-local points, outward.
std::set<std::pair<Tri, bool>> prescribed(unsigned mask, const std::array<int, 6>& rank, int f) {
    unsigned face_mask = 0;
    for (int k = 0; k < 3; ++k)
        if (mask >> kTetFaceEdges[f][k] & 1u) face_mask |= 1u << k;
    int longer = 0;
    if (std::popcount(face_mask) == 2) {
        int best = -1;
        for (int k = 0; k < 3; ++k)
            if ((face_mask >> k & 1u) && (best < 0 || rank[kTetFaceEdges[f][k]] > rank[kTetFaceEdges[f][best]]))
                best = k;
        longer = best;
    }
    std::set<std::pair<Tri, bool>> out;
    const TriSplitTemplate& t = kTriTemplates[face_mask][longer];
    for (int c = 0; c < t.child_count; ++c) {
        Tri tri;
        for (int k = 0; k < 3; ++k) {
            const int p = t.children[c][k];
            tri[k] = p < 3 ? kTetFaceCorners[f][p] : 4 + kTetFaceEdges[f][p - 3];
        }
        out.insert(canonical_triangle(tri));
    }
    return out;
}

struct Shape {
    const char* name;
    std::array<Vec3, 4> p;
};

std::vector<Shape> shapes() {
    std::vector<Shape> s = {
        {"regular", {{{0, 0, 0}, {1, 1, 0}, {0, 1, 1}, {1, 0, 1}}}},
        {"flat", {{{0, 0, 0}, {1, 0, 0}, {0.3, 1, 0}, {0.4, 0.3, 1e-3}}}},
        {"needle", {{{0, 0, 0}, {100, 0.1, 0}, {50, 1, 0.2}, {60, 0.3, 1}}}},
    };
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 3; ++i) {
        Shape r{"random", {}};
        for (auto& q : r.p)
            q = {u(rng), u(rng), u(rng)};
        if (orient3d(r.p[0], r.p[1], r.p[2], r.p[3]) < 0) std::swap(r.p[2], r.p[3]);
        s.push_back(r);
    }
    return s;
}

}  // namespace

TEST_CASE("tet_templates: the committed table is the generator's output", "[core][tet_templates]") {
    std::ifstream in(TETSTREAM_SOURCE_DIR "/core/include/tetstream/core/tet_templates.inc", std::ios::binary);
    REQUIRE(in);
    std::stringstream text;
    text << in.rdbuf();
    CHECK(text.str() == format_tet_templates(generate_tet_templates()));
}

TEST_CASE("tet_templates: 225 cases arise from strict orders, all realisable, and 14 twisted prisms never arise",
          "[core][tet_templates]") {
    int assignments = 0, unrealisable = 0;
    for (unsigned mask = 0; mask < 64; ++mask)
        for (unsigned bits = 0; bits < (mask == 63 ? 1u : 16u); ++bits) {
            bool valid = true;
            for (int f = 0; f < 4; ++f)
                if ((bits >> f & 1u) && !face_has_diagonal(mask, f)) valid = false;
            if (!valid) {
                CHECK(kTetTemplateIndex[mask][bits] == kNoSuchCase);
                continue;
            }
            ++assignments;
            if (kTetTemplateIndex[mask][bits] == kUnrealisable) {
                ++unrealisable;
                CHECK(enumerate_tet_subdivisions(mask, bits).empty());
            }
        }
    CHECK(assignments == 239);
    CHECK(unrealisable == 14);

    std::set<std::pair<unsigned, unsigned>> arising;
    std::array<int, 6> rank{0, 1, 2, 3, 4, 5};
    do {
        for (unsigned mask = 0; mask < 64; ++mask)
            arising.insert({mask, diagonal_bits(mask, rank)});
    } while (std::next_permutation(rank.begin(), rank.end()));
    CHECK(arising.size() == 225);
    for (const auto& [mask, bits] : arising)
        REQUIRE(kTetTemplateIndex[mask][bits] >= 0);
    // Configuration 6: one template per octahedron diagonal.
    for (int d = 0; d < 3; ++d)
        CHECK(kTetTemplateIndex[63][d] >= 0);
}

TEST_CASE("tet_templates: every pattern under every strict order, on several shapes", "[core][tet_templates]") {
    for (const Shape& shape : shapes()) {
        INFO("shape " << shape.name);
        std::array<Vec3, 10> point;
        for (int i = 0; i < 4; ++i)
            point[i] = shape.p[i];
        for (int e = 0; e < 6; ++e)
            point[4 + e] = scale(add(shape.p[kTetEdgeCorners[e][0]], shape.p[kTetEdgeCorners[e][1]]), 0.5);
        const double parent = orient3d(point[0], point[1], point[2], point[3]);
        REQUIRE(parent > 0);
        std::array<int, 6> rank{0, 1, 2, 3, 4, 5};
        long checked = 0;
        do {
            for (unsigned mask = 0; mask < 64; ++mask)
                for (unsigned slot = 0; slot < (mask == 63 ? 3u : 1u); ++slot) {
                    const unsigned bits = mask == 63 ? slot : diagonal_bits(mask, rank);
                    const std::int16_t index = kTetTemplateIndex[mask][bits];
                    REQUIRE(index >= 0);
                    const TetSplitTemplate& t = kTetTemplates[index];
                    double sum = 0;
                    std::map<Tri, std::vector<bool>> faces;
                    for (int c = 0; c < t.child_count; ++c) {
                        const auto& ch = t.children[c];
                        for (int k = 0; k < 4; ++k)
                            REQUIRE((ch[k] < 4 || (mask >> (ch[k] - 4) & 1u)));
                        const double v = orient3d(point[ch[0]], point[ch[1]], point[ch[2]], point[ch[3]]);
                        REQUIRE(v > 0.0);
                        sum += v;
                        for (const auto& fc : kTetFaceCorners) {
                            const auto [tri, odd] = canonical_triangle({ch[fc[0]], ch[fc[1]], ch[fc[2]]});
                            faces[tri].push_back(odd);
                        }
                    }
                    REQUIRE(std::fabs(sum - parent) <= 1e-12 * parent);
                    std::array<std::set<std::pair<Tri, bool>>, 4> on_parent_face;
                    for (const auto& [tri, uses] : faces) {
                        int face = -1;
                        for (int f = 0; f < 4; ++f)
                            if (on_face(tri[0], f) && on_face(tri[1], f) && on_face(tri[2], f)) face = f;
                        if (face >= 0) {
                            REQUIRE(uses.size() == 1);
                            on_parent_face[face].insert({tri, uses[0]});
                        } else {
                            REQUIRE(uses.size() == 2);  // interior: two children, opposite sides
                            REQUIRE(uses[0] != uses[1]);
                        }
                    }
                    for (int f = 0; f < 4; ++f)
                        REQUIRE(on_parent_face[f] == prescribed(mask, rank, f));
                    ++checked;
                }
        } while (std::next_permutation(rank.begin(), rank.end()));
        CHECK(checked == 720 * 66);
    }
}

TEST_CASE("tet_templates: edge data derived from the children", "[core][tet_templates]") {
    for (const TetSplitTemplate& t : kTetTemplates) {
        TetSplitTemplate copy = t;
        derive_template_edges(copy);
        CHECK(copy.new_edges == t.new_edges);
        CHECK(copy.child_edge == t.child_edge);
        REQUIRE(t.new_edge_count <= kMaxNewEdges);
        for (int c = 0; c < t.child_count; ++c)
            for (int k = 0; k < 6; ++k) {
                const int a = t.children[c][kTetEdgeCorners[k][0]], b = t.children[c][kTetEdgeCorners[k][1]];
                if (a < 4 && b < 4) {
                    CHECK(t.child_edge[c][k] == kParentEdge);
                } else {
                    REQUIRE(t.child_edge[c][k] < t.new_edge_count);
                    const auto& e = t.new_edges[t.child_edge[c][k]];
                    CHECK(((e[0] == a && e[1] == b) || (e[0] == b && e[1] == a)));
                }
            }
    }
}
