// Tests of core/breadth_first.h: the breadth-first traversal gives the
// depth-first engine's leaves, in its order, bit for bit, deciding each
// distinct edge of a unit once, in memory bounded by its budget.
#include <catch2/catch.hpp>
#include <limits>
#include <set>
#include <utility>

#include "mesh_check.h"
#include "tetstream/core/breadth_first.h"
#include "tetstream/criteria/analytic_sphere.h"

using namespace tetstream;

namespace {

/// A leaf and the input it came from.
struct Leaf {
    std::size_t input;
    std::array<Vertex, 4> v;
};

struct LeafSink {
    std::vector<Leaf>* leaves;
    std::size_t input = 0;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        leaves->push_back({input, {a, b, c, d}});
    }
};

/// Every field of every vertex, bit for bit, and the inputs.
void require_identical(const std::vector<Leaf>& x, const std::vector<Leaf>& y) {
    REQUIRE(x.size() == y.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
        REQUIRE(x[i].input == y[i].input);
        for (int k = 0; k < 4; ++k) {
            const Vertex& a = x[i].v[k];
            const Vertex& b = y[i].v[k];
            REQUIRE(a.key == b.key);
            REQUIRE(a.position == b.position);
            REQUIRE(a.level == b.level);
            REQUIRE(a.input_faces == b.input_faces);
            REQUIRE(a.size_exponent == b.size_exponent);
            REQUIRE(a.attributes == b.attributes);
        }
    }
}

/// The mesh's vertices, sampled once as a chunk's are.
template <class Criterion>
std::vector<Vertex> sampled_vertices(const test::TetMesh& mesh, Criterion& criterion) {
    std::vector<Vertex> v;
    for (std::uint32_t i = 0; i < mesh.points.size(); ++i) {
        v.push_back(make_input_vertex(mesh.points[i], i));
        if constexpr (SamplingCriterion<Criterion>) criterion.sample(v.back());
    }
    return v;
}

struct Run {
    std::vector<Leaf> leaves;
    RefineCounters counters;
};

template <class Criterion>
Run depth_first(const test::TetMesh& mesh, const RefineLimits& limits, Criterion criterion) {
    const std::vector<Vertex> v = sampled_vertices(mesh, criterion);
    Run run;
    TetRefiner refiner(limits);
    LeafSink sink{&run.leaves};
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
        sink.input = t;
        refiner.refine(v.data(), mesh.tets[t], criterion, sink, corners_sampled);
    }
    run.counters = refiner.counters();
    return run;
}

/// Breadth-first over batches of `batch` inputs, as work blocks of a chunk.
template <class Criterion>
Run breadth_first(const test::TetMesh& mesh, const RefineLimits& limits, Criterion criterion,
                  std::uint32_t max_elements = BreadthFirstSettings{}.max_elements, std::size_t batch = 256) {
    const std::vector<Vertex> v = sampled_vertices(mesh, criterion);
    Run run;
    BreadthFirstRefiner refiner(limits, {max_elements});
    LeafSink sink{&run.leaves};
    for (std::size_t first = 0; first < mesh.tets.size(); first += batch) {
        const std::size_t n = std::min(batch, mesh.tets.size() - first);
        refiner.refine(
            v.data(), n, [&](std::size_t i) -> const std::array<std::uint32_t, 4>& { return mesh.tets[first + i]; },
            criterion, sink, [&](std::size_t i) { sink.input = first + i; }, corners_sampled);
    }
    run.counters = refiner.counters();
    return run;
}

/// The sphere through the engine's cache (not cheaper than it), keeping
/// phi at each decided edge's midpoint, NaN for every third edge.
struct KeepingSphere {
    AnalyticSphereCriterion sphere;
    std::uint64_t decided = 0;
    void sample(Vertex& v) const { sphere.sample(v); }
    bool operator()(const Vertex& a, const Vertex& b) const { return sphere(a, b); }
    bool decide(const Vertex& a, const Vertex& b, double& kept) {
        kept = ++decided % 3 == 0 ? std::numeric_limits<double>::quiet_NaN() : sphere.phi(midpoint_position(a, b));
        return sphere(a, b);
    }
    void sample_midpoint(Vertex& m, double kept) const {
        if (std::isnan(kept))
            sphere.sample(m);
        else
            m.attributes[0] = kept;
    }
};
static_assert(EdgeValueCriterion<KeepingSphere>);

using SettlingHash = test::SettlingHashCriterion;
static_assert(TetrahedronSettlingCriterion<SettlingHash>);

/// Records every edge it is asked about, by its endpoints' keys.
struct RecordingSphere {
    AnalyticSphereCriterion sphere;
    std::multiset<std::pair<VertexKey, VertexKey>>* asked;
    void sample(Vertex& v) const { sphere.sample(v); }
    bool operator()(const Vertex& a, const Vertex& b) const {
        asked->insert({a.key, b.key});  // canonical order: a.key < b.key
        return sphere(a, b);
    }
};

}  // namespace

TEST_CASE("breadth-first: the depth-first leaves, in their order, bit for bit, for every kind of criterion",
          "[core][breadth_first]") {
    const test::TetMesh mesh = test::kuhn_mesh(4, 0.1, 3);
    const AnalyticSphereCriterion sphere({0.5, 0.5, 0.5}, 0.3);
    for (const double max_length : {std::numeric_limits<double>::infinity(), 0.2}) {
        INFO("max_length " << max_length);
        RefineLimits limits;
        limits.min_length = 0.02;
        limits.max_length = max_length;
        SECTION("the analytic sphere: sampling, deciding in pairs") {
            const Run d = depth_first(mesh, limits, sphere), b = breadth_first(mesh, limits, sphere);
            require_identical(d.leaves, b.leaves);
            CHECK(b.counters.inputs == mesh.tets.size());
            CHECK(b.counters.leaves == b.leaves.size());
            CHECK(b.counters.splits == d.counters.splits);
            CHECK(b.leaves.size() > 20 * mesh.tets.size());
        }
        SECTION("a criterion keeping a value for its midpoints") {
            const Run d = depth_first(mesh, limits, KeepingSphere{sphere}),
                      b = breadth_first(mesh, limits, KeepingSphere{sphere});
            require_identical(d.leaves, b.leaves);
            CHECK(b.counters.evaluations < d.counters.evaluations);
        }
        SECTION("a settling criterion, the level rule, octahedra of every diagonal") {
            limits.max_level = 4;
            for (const auto diagonal : {OctahedronDiagonal::shortest, OctahedronDiagonal::first}) {
                limits.octahedron_diagonal = diagonal;
                const Run d = depth_first(mesh, limits, SettlingHash{{5, 3}}),
                          b = breadth_first(mesh, limits, SettlingHash{{5, 3}});
                require_identical(d.leaves, b.leaves);
                CHECK(b.counters.settled == d.counters.settled);
                CHECK(b.counters.settled > 0);
            }
        }
        SECTION("uniform refinement, a batch of one input") {
            limits.max_level = 2;
            const Run d = depth_first(mesh, limits, SplitAll{}),
                      b = breadth_first(mesh, limits, SplitAll{}, 1u << 18, 1);
            require_identical(d.leaves, b.leaves);
            CHECK(b.leaves.size() == 64 * mesh.tets.size());
        }
    }
}

TEST_CASE("breadth-first: each distinct edge of a unit reaches the criterion once", "[core][breadth_first]") {
    // Depth-first asks again about an edge its cache forgot, or one of
    // another input; breadth-first never, within a batch.
    const test::TetMesh mesh = test::kuhn_mesh(3, 0.1, 5);
    RefineLimits limits;
    limits.min_length = 0.02;
    std::multiset<std::pair<VertexKey, VertexKey>> asked_bf, asked_df;
    const AnalyticSphereCriterion sphere({0.5, 0.5, 0.5}, 0.3);
    const Run b = breadth_first(mesh, limits, RecordingSphere{sphere, &asked_bf}, 1u << 18, mesh.tets.size());
    const Run d = depth_first(mesh, limits, RecordingSphere{sphere, &asked_df});
    require_identical(d.leaves, b.leaves);
    const std::set<std::pair<VertexKey, VertexKey>> distinct(asked_bf.begin(), asked_bf.end());
    CHECK(distinct.size() == asked_bf.size());
    CHECK(b.counters.evaluations == asked_bf.size());
    CHECK(std::set<std::pair<VertexKey, VertexKey>>(asked_df.begin(), asked_df.end()) == distinct);
    CHECK(asked_df.size() > asked_bf.size());
    CHECK(b.counters.decisions < d.counters.decisions);
}

TEST_CASE("breadth-first: past its budget a unit is refined depth-first, with the same leaves",
          "[core][breadth_first]") {
    // One input exploding under uniform refinement, and a box, each on a
    // budget far below their trees: most of the work goes depth-first.
    RefineLimits limits;
    limits.max_level = 4;
    test::TetMesh one;
    one.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    one.tets = {{0, 1, 2, 3}};
    for (const std::uint32_t budget : {64u, 1000u}) {
        INFO("budget " << budget);
        const Run d = depth_first(one, limits, SplitAll{}), b = breadth_first(one, limits, SplitAll{}, budget);
        require_identical(d.leaves, b.leaves);
        CHECK(b.leaves.size() == 4096);
        CHECK(b.counters.max_elements <= budget);
        CHECK(b.counters.depth_first_elements > 0);
    }
    const test::TetMesh mesh = test::kuhn_mesh(3, 0.1, 5);
    limits.min_length = 0.02;
    const AnalyticSphereCriterion sphere({0.5, 0.5, 0.5}, 0.3);
    const Run d = depth_first(mesh, limits, sphere), b = breadth_first(mesh, limits, sphere, 200);
    require_identical(d.leaves, b.leaves);
    CHECK(b.counters.max_elements <= 200);
    CHECK(b.counters.depth_first_elements > 0);
    const Run whole = breadth_first(mesh, limits, sphere);
    CHECK(whole.counters.depth_first_elements == 0);
}

TEST_CASE("breadth-first: an inverted input is refused before any leaf, by its place", "[core][breadth_first]") {
    test::TetMesh mesh = test::kuhn_mesh(2, 0.0, 1);
    std::swap(mesh.tets[5][0], mesh.tets[5][1]);
    BreadthFirstRefiner refiner;
    std::vector<Leaf> leaves;
    LeafSink sink{&leaves};
    std::vector<Vertex> v;
    for (std::uint32_t i = 0; i < mesh.points.size(); ++i)
        v.push_back(make_input_vertex(mesh.points[i], i));
    SplitAll all;
    try {
        refiner.refine(
            v.data(), mesh.tets.size(),
            [&](std::size_t i) -> const std::array<std::uint32_t, 4>& { return mesh.tets[i]; }, all, sink,
            [](std::size_t) {}, corners_sampled);
        FAIL("no error");
    } catch (const BatchInputError& e) {
        CHECK(e.input() == 5);
        CHECK(std::string(e.what()).find("inverted") != std::string::npos);
    }
    CHECK(leaves.empty());
    CHECK_THROWS_AS(BreadthFirstRefiner({}, {63}), RefineError);
    CHECK_THROWS_AS(BreadthFirstRefiner({}, {(1u << 26) + 1}), RefineError);
    RefineLimits bad;
    bad.max_level = kLevelCeiling + 1;
    CHECK_THROWS_AS(BreadthFirstRefiner(bad), RefineError);
    CHECK(std::string(traversal_name(Traversal::breadth_first)) == "breadth-first");
}
