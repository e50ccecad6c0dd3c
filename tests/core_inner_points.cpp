// Tests of core/inner_points.h: Fig. 4's face and volume points. A sphere
// smaller than the cells, inside a tetrahedron or across a face, that no
// edge crosses: the edge scheme with a crossing rule makes no leaf near
// it; with inner points it does, and the leaves conform (the independent
// checker) and fill the input. A face point is one vertex, bit for bit,
// whichever order its corners come in.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include "mesh_check.h"
#include "tetstream/core/inner_points.h"

using namespace tetstream;

namespace {

/// A ball: split an edge whose ends are on either side (the edges see the
/// ball only where they cross it).
struct CrossingBall {
    Vec3 center;
    double radius;
    bool inside(const Vec3& x) const { return squared_distance(x, center) < radius * radius; }
    bool operator()(const Vertex& a, const Vertex& b) const { return inside(a.position) != inside(b.position); }
};

/// Fig. 4's criteria for the ball: a face or a tetrahedron whose corners
/// are all outside but a point of a lattice over it (spacing at most
/// `spacing`) is inside, above a size: a face's least altitude, a
/// tetrahedron's least height. Points in key order, so a face's answer is
/// the face's alone.
struct BallInside {
    CrossingBall ball;
    double spacing, least_size;

    template <std::size_t N>
    bool lattice_hits(std::array<const Vertex*, N> v) const {
        std::sort(v.begin(), v.end(), [](const Vertex* a, const Vertex* b) { return a->key < b->key; });
        double longest = 0;
        for (std::size_t i = 0; i < N; ++i)
            for (std::size_t j = i + 1; j < N; ++j)
                longest = std::max(longest, std::sqrt(squared_distance(v[i]->position, v[j]->position)));
        const int n = std::max(2, int(std::ceil(longest / spacing)));
        for (int i = 0; i <= n; ++i)
            for (int j = 0; i + j <= n; ++j)
                for (int k = 0; N == 4 ? i + j + k <= n : k == 0; ++k) {
                    const double w[4] = {double(i) / n, double(j) / n, double(k) / n, double(n - i - j - k) / n};
                    Vec3 x{0, 0, 0};
                    for (std::size_t c = 0; c < N; ++c)
                        x = add(x, scale(v[c]->position, N == 4 ? w[c] : c == 2 ? w[3] : w[c]));
                    if (ball.inside(x)) return true;
                }
        return false;
    }
    bool splits_face(const Vertex& a, const Vertex& b, const Vertex& c) const {
        if (ball.inside(a.position) || ball.inside(b.position) || ball.inside(c.position)) return false;
        const double area2 = 2 * triangle_area(a.position, b.position, c.position);
        const double longest =
            std::sqrt(std::max({squared_distance(a.position, b.position), squared_distance(b.position, c.position),
                                squared_distance(c.position, a.position)}));
        if (!(area2 / longest > least_size)) return false;
        return lattice_hits<3>({&a, &b, &c});
    }
    bool splits_volume(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) const {
        for (const Vertex* v : {&a, &b, &c, &d})
            if (ball.inside(v->position)) return false;
        const double six_volume = orient3d(a.position, b.position, c.position, d.position);
        const double largest_face = 2 * std::max({triangle_area(b.position, c.position, d.position),
                                                  triangle_area(a.position, c.position, d.position),
                                                  triangle_area(a.position, b.position, d.position),
                                                  triangle_area(a.position, b.position, c.position)});
        if (!(six_volume / largest_face > least_size)) return false;
        return lattice_hits<4>({&a, &b, &c, &d});
    }
};

struct LeafCollector {
    std::vector<test::Leaf>* out;
    std::uint32_t input = 0;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        out->push_back({{a, b, c, d}, input});
    }
};

/// Distance of the nearest leaf corner to the ball's surface.
double nearest_to_surface(const std::vector<test::Leaf>& leaves, const CrossingBall& ball) {
    double best = 1e300;
    for (const test::Leaf& l : leaves)
        for (const Vertex& v : l.v)
            best = std::min(best, std::abs(std::sqrt(squared_distance(v.position, ball.center)) - ball.radius));
    return best;
}

struct Refined {
    std::vector<test::Leaf> leaves;
    InnerPointCounters inner;
};

Refined refine(const test::TetMesh& mesh, const CrossingBall& ball, bool inner_points, std::uint32_t max_level = 12) {
    RefineLimits limits;
    limits.max_level = max_level;
    Refined r;
    LeafCollector sink{&r.leaves};
    BallInside inner{ball, ball.radius / 4, ball.radius / 16};
    TetRefiner plain(limits);
    InnerPointRefiner with_points(limits);
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
        sink.input = static_cast<std::uint32_t>(t);
        CrossingBall criterion = ball;
        if (inner_points)
            with_points.refine(mesh.corners(t), criterion, inner, sink);
        else
            plain.refine(mesh.corners(t), criterion, sink);
    }
    r.inner = with_points.inner_counters();
    return r;
}

void require_conforming(const test::TetMesh& mesh, const std::vector<test::Leaf>& leaves) {
    const test::ConformityReport r = test::check_tet_conformity(mesh, leaves);
    for (const auto& e : r.errors)
        UNSCOPED_INFO(e);
    REQUIRE(r.ok());
    CHECK(r.leaf_volume == Approx(r.input_volume).epsilon(1e-12));
}

Vec3 centroid(const test::TetMesh& m, std::size_t t, std::initializer_list<int> corners) {
    Vec3 c{0, 0, 0};
    for (const int k : corners)
        c = add(c, m.points[m.tets[t][k]]);
    return scale(c, 1.0 / double(corners.size()));
}

}  // namespace

TEST_CASE("inner_points: a ball inside a tetrahedron, which no edge crosses, is found by the volume point",
          "[core][inner_points]") {
    const test::TetMesh mesh = test::kuhn_mesh(3, 0.0, 1);
    const std::size_t host = 40;
    // A ball about the host's centroid, well inside it (a Kuhn cell's
    // tetrahedra have inradius about 0.05 at this size).
    const CrossingBall ball{centroid(mesh, host, {0, 1, 2, 3}), 0.02};
    const Refined plain = refine(mesh, ball, false);
    CHECK(plain.leaves.size() == mesh.tets.size());  // the edges see nothing
    CHECK(nearest_to_surface(plain.leaves, ball) > ball.radius);
    const Refined found = refine(mesh, ball, true);
    CHECK(found.inner.inner_points > 0);
    CHECK(found.leaves.size() > mesh.tets.size() + 100);
    CHECK(nearest_to_surface(found.leaves, ball) < ball.radius / 4);
    // Only the host is refined: no other input was touched.
    for (const test::Leaf& l : found.leaves)
        if (l.input != host) CHECK(std::max({l.v[0].level, l.v[1].level, l.v[2].level, l.v[3].level}) == 0);
    require_conforming(mesh, found.leaves);
}

TEST_CASE("inner_points: a ball across a face between two inputs is found from both sides alike",
          "[core][inner_points]") {
    const test::TetMesh mesh = test::kuhn_mesh(3, 0.0, 1);
    // An interior face: face 0 of some tetrahedron shared with another.
    std::size_t host = 0;
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
        const Vec3 c = centroid(mesh, t, {1, 2, 3});
        if (c[0] > 0.2 && c[0] < 0.8 && c[1] > 0.2 && c[1] < 0.8 && c[2] > 0.2 && c[2] < 0.8) {
            host = t;
            break;
        }
    }
    const CrossingBall ball{centroid(mesh, host, {1, 2, 3}), 0.015};
    const Refined plain = refine(mesh, ball, false);
    CHECK(plain.leaves.size() == mesh.tets.size());
    const Refined found = refine(mesh, ball, true);
    CHECK(found.inner.face_points >= 2);  // once from each side
    CHECK(nearest_to_surface(found.leaves, ball) < ball.radius / 4);
    std::set<std::uint32_t> refined;
    for (const test::Leaf& l : found.leaves)
        if (std::max({l.v[0].level, l.v[1].level, l.v[2].level, l.v[3].level}) > 0) refined.insert(l.input);
    CHECK(refined.size() == 2);  // the two tetrahedra that share the face
    require_conforming(mesh, found.leaves);
    // At the level limit a face point is refused by the face's own levels,
    // never by a fourth corner's, which the other side does not share.
    for (const std::uint32_t level : {1u, 2u, 3u, 5u}) {
        INFO("max level " << level);
        require_conforming(mesh, refine(mesh, ball, true, level).leaves);
    }
}

TEST_CASE("inner_points: a face point is one vertex, bit for bit, from its corners in any order",
          "[core][inner_points]") {
    const test::TetMesh mesh = test::kuhn_mesh(2, 0.1, 7);
    const std::array<Vertex, 4> c = mesh.corners(5);
    Vertex first;
    make_face_point(c[0], c[1], c[2], first);
    std::array<int, 3> order{0, 1, 2};
    do {
        Vertex p;
        make_face_point(c[order[0]], c[order[1]], c[order[2]], p);
        CHECK(p.key == first.key);
        CHECK(p.position == first.position);
        CHECK(p.level == first.level);
    } while (std::next_permutation(order.begin(), order.end()));
    CHECK(first.level == std::max({c[0].level, c[1].level, c[2].level}) + 1);
    // Not a midpoint's key, nor the inner point's.
    Vertex inner;
    make_inner_point(c[0], c[1], c[2], c[3], inner);
    CHECK_FALSE(inner.key == first.key);
    for (int i = 0; i < 3; ++i)
        for (int j = i + 1; j < 3; ++j) {
            Vertex m;
            make_midpoint(c[i], c[j], m);
            CHECK_FALSE(m.key == first.key);
        }
}
