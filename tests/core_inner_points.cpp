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

#include "conformity_check.h"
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
/// are all outside but a point of a lattice strictly inside it (spacing at
/// most `spacing`) is inside, above a size: a face's least altitude, a
/// tetrahedron's least height. The point is the lattice point nearest the
/// centre. The refiner passes the corners in key order; the criterion
/// checks that it does.
struct BallInside {
    CrossingBall ball;
    double spacing, least_size;
    bool corners_in_key_order = true;

    template <std::size_t N>
    bool deepest_inside(const std::array<const Vertex*, N>& v, Vec3& at) {
        for (std::size_t i = 1; i < N; ++i)
            if (!(v[i - 1]->key < v[i]->key)) corners_in_key_order = false;
        if (!test::corner_box_meets_ball(v, ball.center, ball.radius)) return false;
        double longest = 0;
        for (std::size_t i = 0; i < N; ++i) {
            if (ball.inside(v[i]->position)) return false;  // an edge sees it
            for (std::size_t j = i + 1; j < N; ++j)
                longest = std::max(longest, std::sqrt(squared_distance(v[i]->position, v[j]->position)));
        }
        const int n = std::max(int(N), int(std::ceil(longest / spacing)));
        double nearest = ball.radius * ball.radius;
        bool found = false;
        for_each_inner_lattice_point<N>(v, n, [&](const Vec3& x, int) {
            const double d2 = squared_distance(x, ball.center);
            if (d2 < nearest) {
                nearest = d2;
                at = x;
                found = true;
            }
        });
        return found;
    }
    bool face_point(const Vertex& a, const Vertex& b, const Vertex& c, Vec3& at) {
        const double area2 = 2 * triangle_area(a.position, b.position, c.position);
        const double longest =
            std::sqrt(std::max({squared_distance(a.position, b.position), squared_distance(b.position, c.position),
                                squared_distance(c.position, a.position)}));
        if (!(area2 / longest > least_size)) return false;
        return deepest_inside<3>({&a, &b, &c}, at);
    }
    bool inner_point(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d, Vec3& at) {
        const double six_volume = orient3d(a.position, b.position, c.position, d.position);
        const double largest_face = 2 * std::max({triangle_area(b.position, c.position, d.position),
                                                  triangle_area(a.position, c.position, d.position),
                                                  triangle_area(a.position, b.position, d.position),
                                                  triangle_area(a.position, b.position, c.position)});
        if (!(std::fabs(six_volume) / largest_face > least_size)) return false;
        return deepest_inside<4>({&a, &b, &c, &d}, at);
    }
};

struct BallRefinement {
    std::vector<test::Leaf> leaves;
    InnerPointCounters inner;
    bool corners_in_key_order = true;
};

BallRefinement refine_ball(const test::TetMesh& mesh, const CrossingBall& ball, bool inner_points,
                           std::uint32_t max_level = 12) {
    RefineLimits limits;
    limits.max_level = max_level;
    BallRefinement r;
    test::LeafCollector sink{&r.leaves};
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
    r.corners_in_key_order = inner.corners_in_key_order;
    return r;
}

}  // namespace

TEST_CASE("inner_points: a ball inside a tetrahedron, which no edge crosses, is found by the volume point",
          "[core][inner_points]") {
    const test::TetMesh mesh = test::kuhn_mesh(3, 0.0, 1);
    const std::size_t host = 40;
    // A ball about the host's centroid, well inside it (a Kuhn cell's
    // tetrahedra have inradius about 0.05 at this size).
    const CrossingBall ball{test::corner_centroid(mesh, host, {0, 1, 2, 3}), 0.02};
    const BallRefinement plain = refine_ball(mesh, ball, false);
    CHECK(plain.leaves.size() == mesh.tets.size());  // the edges see nothing
    CHECK(test::nearest_corner_to_sphere(plain.leaves, ball.center, ball.radius) > ball.radius);
    const BallRefinement found = refine_ball(mesh, ball, true);
    CHECK(found.inner.inner_points > 0);
    CHECK(found.leaves.size() > mesh.tets.size() + 100);
    CHECK(test::nearest_corner_to_sphere(found.leaves, ball.center, ball.radius) < ball.radius / 4);
    CHECK(found.corners_in_key_order);
    // Only the host is refined: no other input was touched.
    for (const test::Leaf& l : found.leaves)
        if (l.input != host) CHECK(std::max({l.v[0].level, l.v[1].level, l.v[2].level, l.v[3].level}) == 0);
    test::require_conforming_and_filling(mesh, found.leaves);
}

TEST_CASE("inner_points: a ball across a face between two inputs is found from both sides alike",
          "[core][inner_points]") {
    const test::TetMesh mesh = test::kuhn_mesh(3, 0.0, 1);
    // An interior face: face 0 of some tetrahedron shared with another.
    const std::size_t host = test::first_interior_face_host(mesh);
    const CrossingBall ball{test::corner_centroid(mesh, host, {1, 2, 3}), 0.015};
    const BallRefinement plain = refine_ball(mesh, ball, false);
    CHECK(plain.leaves.size() == mesh.tets.size());
    const BallRefinement found = refine_ball(mesh, ball, true);
    CHECK(found.inner.face_points >= 2);  // once from each side
    CHECK(found.corners_in_key_order);
    CHECK(test::nearest_corner_to_sphere(found.leaves, ball.center, ball.radius) < ball.radius / 4);
    std::set<std::uint32_t> refined;
    for (const test::Leaf& l : found.leaves)
        if (std::max({l.v[0].level, l.v[1].level, l.v[2].level, l.v[3].level}) > 0) refined.insert(l.input);
    CHECK(refined.size() == 2);  // the two tetrahedra that share the face
    test::require_conforming_and_filling(mesh, found.leaves);
    // At the level limit a face point is refused by the face's own levels,
    // never by a fourth corner's, which the other side does not share.
    for (const std::uint32_t level : {1u, 2u, 3u, 5u}) {
        INFO("max level " << level);
        test::require_conforming_and_filling(mesh, refine_ball(mesh, ball, true, level).leaves);
    }
}

TEST_CASE("inner_points: a face point is one vertex, bit for bit, from its corners in any order",
          "[core][inner_points]") {
    const test::TetMesh mesh = test::kuhn_mesh(2, 0.1, 7);
    const std::array<Vertex, 4> c = mesh.corners(5);
    const Vec3 at = scale(add(add(c[0].position, c[1].position), c[2].position), 1.0 / 3.0);
    Vertex first;
    make_face_point(c[0], c[1], c[2], at, first);
    std::array<int, 3> order{0, 1, 2};
    do {
        Vertex p;
        make_face_point(c[order[0]], c[order[1]], c[order[2]], at, p);
        CHECK(p.key == first.key);
        CHECK(p.position == first.position);
        CHECK(p.level == first.level);
        CHECK(p.size_exponent == first.size_exponent);
        CHECK(p.input_faces == first.input_faces);
    } while (std::next_permutation(order.begin(), order.end()));
    CHECK(first.level == std::max({c[0].level, c[1].level, c[2].level}) + 1);
    // Not a midpoint's key, nor the inner point's.
    Vertex inner;
    make_inner_point(c[0], c[1], c[2], c[3], at, inner);
    CHECK_FALSE(inner.key == first.key);
    for (int i = 0; i < 3; ++i)
        for (int j = i + 1; j < 3; ++j) {
            Vertex m;
            make_midpoint(c[i], c[j], m);
            CHECK_FALSE(m.key == first.key);
        }
}

TEST_CASE("inner_points: the inner lattice lies strictly inside, each point once, the same from the same order",
          "[core][inner_points]") {
    const test::TetMesh mesh = test::kuhn_mesh(1, 0.1, 3);
    const std::array<Vertex, 4> c = mesh.corners(2);
    for (const int n : {4, 5, 9}) {
        std::vector<Vec3> points;
        for_each_inner_lattice_point<4>({&c[0], &c[1], &c[2], &c[3]}, n,
                                        [&](const Vec3& x, int) { points.push_back(x); });
        // (n-1 choose 3) points with every weight at least 1.
        CHECK(points.size() == std::size_t((n - 1) * (n - 2) * (n - 3) / 6));
        for (const Vec3& x : points)
            for (int f = 0; f < 4; ++f) {
                std::array<Vec3, 4> t{c[0].position, c[1].position, c[2].position, c[3].position};
                t[std::size_t(f)] = x;
                CHECK(orient3d(t[0], t[1], t[2], t[3]) > 0);  // x on the inner side of every face
            }
        std::vector<Vec3> again;
        for_each_inner_lattice_point<4>({&c[0], &c[1], &c[2], &c[3]}, n,
                                        [&](const Vec3& x, int) { again.push_back(x); });
        CHECK(again == points);
        std::size_t faces = 0;
        for_each_inner_lattice_point<3>({&c[0], &c[1], &c[2]}, n, [&](const Vec3&, int) { ++faces; });
        CHECK(faces == std::size_t((n - 1) * (n - 2) / 2));
    }
}
