// Tests of core/edge_marks.h: derived edge marks. The set answers for an
// edge in either endpoint order; mark_leaf marks a face's three edges or a
// leaf's six. Rounds of marks over a Kuhn mesh find a ball inside a
// tetrahedron and one across a face, which no edge crosses: the leaves
// conform (the independent checker), reach the balls, touch only the inputs
// near them, are the same breadth-first and depth-first, and the marks do
// not depend on the order the inputs are refined in.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "conformity_check.h"
#include "mesh_check.h"
#include "tetstream/core/breadth_first.h"
#include "tetstream/core/edge_marks.h"

using namespace tetstream;

namespace {

struct Ball {
    Vec3 center;
    double radius;
    bool inside(const Vec3& x) const { return squared_distance(x, center) < radius * radius; }
};

/// The crossing rule for the ball, or a marked edge.
struct CrossingOrMarked {
    Ball ball;
    const EdgeMarks* marks;
    bool operator()(const Vertex& a, const Vertex& b) const {
        return ball.inside(a.position) != ball.inside(b.position) || marks->contains(a, b);
    }
};

/// The face and volume tests for the ball: corners outside, a point of a
/// lattice strictly inside within it, above a least altitude or height.
struct BallTest {
    Ball ball;
    double spacing, least_size;
    template <std::size_t N>
    bool hits(const std::array<const Vertex*, N>& v) const {
        if (!test::corner_box_meets_ball(v, ball.center, ball.radius)) return false;
        double longest = 0;
        for (std::size_t i = 0; i < N; ++i) {
            if (ball.inside(v[i]->position)) return false;
            for (std::size_t j = i + 1; j < N; ++j)
                longest = std::max(longest, std::sqrt(squared_distance(v[i]->position, v[j]->position)));
        }
        bool hit = false;
        for_each_inner_lattice_point<N>(v, std::max(int(N), int(std::ceil(longest / spacing))),
                                        [&](const Vec3& x, int) { hit = hit || ball.inside(x); });
        return hit;
    }
    bool face_point(const Vertex& a, const Vertex& b, const Vertex& c, Vec3&) const {
        const double longest =
            std::sqrt(std::max({squared_distance(a.position, b.position), squared_distance(b.position, c.position),
                                squared_distance(c.position, a.position)}));
        if (!(2 * triangle_area(a.position, b.position, c.position) / longest > least_size)) return false;
        return hits<3>({&a, &b, &c});
    }
    bool inner_point(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d, Vec3&) const {
        const double largest_face = 2 * std::max({triangle_area(b.position, c.position, d.position),
                                                  triangle_area(a.position, c.position, d.position),
                                                  triangle_area(a.position, b.position, d.position),
                                                  triangle_area(a.position, b.position, c.position)});
        if (!(std::fabs(orient3d(a.position, b.position, c.position, d.position)) / largest_face > least_size))
            return false;
        return hits<4>({&a, &b, &c, &d});
    }
};

struct Collect {
    std::vector<test::Leaf>* out;
    std::uint32_t input = 0;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        out->push_back({{a, b, c, d}, input});
    }
};

std::vector<test::Leaf> refine_all(const test::TetMesh& mesh, const CrossingOrMarked& criterion,
                                   const RefineLimits& limits, bool reverse = false) {
    std::vector<test::Leaf> leaves;
    TetRefiner refiner(limits);
    Collect sink{&leaves};
    for (std::size_t i = 0; i < mesh.tets.size(); ++i) {
        const std::size_t t = reverse ? mesh.tets.size() - 1 - i : i;
        sink.input = static_cast<std::uint32_t>(t);
        CrossingOrMarked c = criterion;
        refiner.refine(mesh.corners(t), c, sink);
    }
    return leaves;
}

struct Rounds {
    EdgeMarks marks;
    unsigned rounds = 0;
};

/// The rounds of core/edge_marks.h over the whole mesh.
Rounds mark_rounds(const test::TetMesh& mesh, const Ball& ball, const RefineLimits& limits, bool reverse = false) {
    Rounds r;
    BallTest test{ball, ball.radius / 4, limits.min_length};
    for (;;) {
        ++r.rounds;
        REQUIRE(r.rounds < 4 * limits.max_level);
        std::vector<MarkedEdge> marked;
        for (const test::Leaf& l : refine_all(mesh, {ball, &r.marks}, limits, reverse))
            mark_leaf(test, l.v[0], l.v[1], l.v[2], l.v[3], marked);
        if (r.marks.add(std::move(marked)) == 0) return r;
    }
}

}  // namespace

TEST_CASE("edge_marks: the set answers for an edge in either order, each edge once", "[core][edge_marks]") {
    const test::TetMesh mesh = test::kuhn_mesh(1, 0.0, 1);
    const std::array<Vertex, 4> c = mesh.corners(0);
    EdgeMarks marks;
    CHECK(marks.add({marked_edge(c[0], c[1]), marked_edge(c[1], c[0]), marked_edge(c[2], c[3])}) == 2);
    CHECK(marks.size() == 2);
    CHECK(marks.contains(c[1], c[0]));
    CHECK(marks.contains(c[3], c[2]));
    CHECK_FALSE(marks.contains(c[0], c[2]));
    CHECK(marks.add({marked_edge(c[0], c[1])}) == 0);  // nothing new
    CHECK(std::is_sorted(marks.edges().begin(), marks.edges().end()));
}

TEST_CASE("edge_marks: a leaf marks a face's three edges, or its six by its volume", "[core][edge_marks]") {
    const test::TetMesh mesh = test::kuhn_mesh(1, 0.0, 1);
    const std::array<Vertex, 4> c = mesh.corners(0);
    const Vec3 inner = test::corner_centroid(mesh, 0, {0, 1, 2, 3}), face = test::corner_centroid(mesh, 0, {1, 2, 3});
    std::vector<MarkedEdge> out;
    BallTest in_volume{{inner, 0.05}, 0.01, 0.0};
    REQUIRE(mark_leaf(in_volume, c[0], c[1], c[2], c[3], out));
    CHECK(out.size() == 6);
    out.clear();
    BallTest on_face{{face, 0.05}, 0.01, 0.0};
    REQUIRE(mark_leaf(on_face, c[0], c[1], c[2], c[3], out));
    REQUIRE(out.size() == 3);
    for (const MarkedEdge& e : out)
        CHECK((e.lo == c[0].key || e.hi == c[0].key) == false);  // face 0 is opposite corner 0
    out.clear();
    BallTest far{{{5, 5, 5}, 0.05}, 0.01, 0.0};
    CHECK_FALSE(mark_leaf(far, c[0], c[1], c[2], c[3], out));
    CHECK(out.empty());
}

TEST_CASE("edge_marks: rounds of marks find balls no edge crosses, and the leaves conform", "[core][edge_marks]") {
    const test::TetMesh mesh = test::kuhn_mesh(3, 0.0, 1);
    RefineLimits limits;
    limits.min_length = 0.01;
    // One ball inside a tetrahedron, one about an interior face.
    const std::size_t face_host = test::first_interior_face_host(mesh);
    for (const Ball ball : {Ball{test::corner_centroid(mesh, 40, {0, 1, 2, 3}), 0.02},
                            Ball{test::corner_centroid(mesh, face_host, {1, 2, 3}), 0.015}}) {
        INFO("ball at " << ball.center[0] << " " << ball.center[1] << " " << ball.center[2]);
        const EdgeMarks none;
        CHECK(refine_all(mesh, {ball, &none}, limits).size() == mesh.tets.size());  // the edges see nothing
        const Rounds r = mark_rounds(mesh, ball, limits);
        CHECK(r.rounds > 2);
        CHECK(r.marks.size() > 6);
        const std::vector<test::Leaf> leaves = refine_all(mesh, {ball, &r.marks}, limits);
        CHECK(leaves.size() > mesh.tets.size() + 100);
        CHECK(test::nearest_corner_to_sphere(leaves, ball.center, ball.radius) < ball.radius / 2);
        test::require_conforming_and_filling(mesh, leaves);
        // Only inputs near the ball are refined: those within a cell of it.
        for (const test::Leaf& l : leaves)
            if (std::max({l.v[0].level, l.v[1].level, l.v[2].level, l.v[3].level}) > 0)
                CHECK(std::sqrt(squared_distance(test::corner_centroid(mesh, l.input, {0, 1, 2, 3}), ball.center)) <
                      0.6);
        // The same marks whatever order the inputs are refined in.
        CHECK(mark_rounds(mesh, ball, limits, true).marks.edges() == r.marks.edges());
        // Breadth-first gives the same leaves: the marks are an edge rule.
        std::vector<test::Leaf> bf;
        BreadthFirstRefiner breadth(limits);
        Collect sink{&bf};
        std::vector<Vertex> vertices;
        for (std::size_t p = 0; p < mesh.points.size(); ++p)
            vertices.push_back(make_input_vertex(mesh.points[p], static_cast<std::uint32_t>(p)));
        CrossingOrMarked criterion{ball, &r.marks};
        breadth.refine(
            vertices.data(), mesh.tets.size(),
            [&](std::size_t i) -> const std::array<std::uint32_t, 4>& { return mesh.tets[i]; }, criterion, sink,
            [&](std::size_t i) { sink.input = static_cast<std::uint32_t>(i); }, corners_sampled);
        REQUIRE(bf.size() == leaves.size());
        for (std::size_t i = 0; i < bf.size(); ++i)
            for (int k = 0; k < 4; ++k)
                REQUIRE(bf[i].v[std::size_t(k)].key == leaves[i].v[std::size_t(k)].key);
    }
}
