// Mesh-level conformity: conforming inputs refined one element at a time,
// with no knowledge of neighbours, give conforming leaves.
#include <catch2/catch.hpp>

#include "mesh_check.h"
#include "tetstream/core/refine.h"
#include "tetstream/criteria/analytic_sphere.h"

using namespace tetstream;

namespace {

template <class Criterion>
test::ConformityReport refine_and_check(const test::TetMesh& mesh, Criterion criterion, std::uint32_t max_level,
                                        double min_length = 0.0, bool reverse_order = false) {
    RefineLimits limits;
    limits.max_level = max_level;
    limits.min_length = min_length;
    TetRefiner refiner(limits);
    std::vector<test::Leaf> leaves;
    test::LeafCollector sink{&leaves};
    for (std::size_t i = 0; i < mesh.tets.size(); ++i) {
        const std::size_t t = reverse_order ? mesh.tets.size() - 1 - i : i;
        sink.input = static_cast<std::uint32_t>(t);
        refiner.refine(mesh.corners(t), criterion, sink);
    }
    return test::check_tet_conformity(mesh, leaves);
}

void require_conforming(const test::ConformityReport& r, std::size_t input_tets) {
    INFO("leaves " << r.leaves << ", interior faces " << r.interior_faces << ", boundary faces " << r.boundary_faces);
    for (const auto& e : r.errors)
        UNSCOPED_INFO(e);
    REQUIRE(r.ok());
    CHECK(r.leaves > input_tets);  // the criterion did refine
    CHECK(r.leaf_volume == Approx(r.input_volume).epsilon(1e-12));
}

}  // namespace

TEST_CASE("conformity: the input meshes themselves conform", "[core][conformity]") {
    for (const auto& mesh :
         {test::kuhn_mesh(3, 0.1, 1), test::kuhn_mesh(3, 0.0, 1), test::random_delaunay_mesh(150, 5)}) {
        std::vector<test::Leaf> leaves;
        for (std::uint32_t t = 0; t < mesh.tets.size(); ++t)
            leaves.push_back({mesh.corners(t), t});
        const auto r = test::check_tet_conformity(mesh, leaves);
        for (const auto& e : r.errors)
            UNSCOPED_INFO(e);
        REQUIRE(r.ok());
    }
}

TEST_CASE("conformity: jittered Kuhn box", "[core][conformity]") {
    const auto mesh = test::kuhn_mesh(5, 0.12, 11);
    require_conforming(refine_and_check(mesh, AnalyticSphereCriterion({0.5, 0.5, 0.5}, 0.3), 30, 0.03),
                       mesh.tets.size());
    require_conforming(refine_and_check(mesh, test::HashCriterion{7, 3}, 4), mesh.tets.size());
    require_conforming(refine_and_check(mesh, SplitAll{}, 2), mesh.tets.size());
}

TEST_CASE("conformity: unjittered Kuhn box full of equal-length ties", "[core][conformity]") {
    const auto mesh = test::kuhn_mesh(4, 0.0, 1);
    require_conforming(refine_and_check(mesh, AnalyticSphereCriterion({0.5, 0.5, 0.5}, 0.3), 30, 0.03),
                       mesh.tets.size());
    require_conforming(refine_and_check(mesh, test::HashCriterion{3, 2}, 4, 0.0, true), mesh.tets.size());
    require_conforming(refine_and_check(mesh, SplitAll{}, 2), mesh.tets.size());
    // Sphere centred on a grid vertex: symmetric, so ties everywhere.
    require_conforming(refine_and_check(mesh, AnalyticSphereCriterion({0.5, 0.5, 0.5}, 0.25), 30, 0.02),
                       mesh.tets.size());
}

TEST_CASE("conformity: random Delaunay meshes", "[core][conformity]") {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
        const auto mesh = test::random_delaunay_mesh(120, seed);
        INFO("seed " << seed << ", " << mesh.tets.size() << " input tetrahedra");
        require_conforming(refine_and_check(mesh, AnalyticSphereCriterion({0.5, 0.5, 0.5}, 0.3), 30, 0.05),
                           mesh.tets.size());
        require_conforming(refine_and_check(mesh, test::HashCriterion{seed, 3}, 3), mesh.tets.size());
        require_conforming(refine_and_check(mesh, SplitAll{}, 1), mesh.tets.size());
    }
}

namespace {
template <class Criterion>
test::ConformityReport refine_tris(const test::TriMesh& mesh, Criterion criterion, std::uint32_t max_level,
                                   double min_length = 0.0) {
    RefineLimits limits;
    limits.max_level = max_level;
    limits.min_length = min_length;
    TriRefiner refiner(limits);
    std::vector<test::LeafTri> leaves;
    struct Sink {
        std::vector<test::LeafTri>* out;
        std::uint32_t input;
        void operator()(const Vertex& a, const Vertex& b, const Vertex& c) { out->push_back({{a, b, c}, input}); }
    } sink{&leaves, 0};
    for (std::uint32_t t = 0; t < mesh.tris.size(); ++t) {
        sink.input = t;
        refiner.refine(mesh.corners(t), criterion, sink);
    }
    return test::check_tri_conformity(mesh, leaves);
}
}  // namespace

TEST_CASE("conformity: triangle meshes", "[core][conformity]") {
    for (double jitter : {0.0, 0.3}) {
        const auto mesh = test::grid_tri_mesh(8, jitter, 4);
        INFO("jitter " << jitter);
        for (const auto& r : {refine_tris(mesh, AnalyticSphereCriterion({0.5, 0.5, 0.0}, 0.3), 30, 0.01),
                              refine_tris(mesh, test::HashCriterion{5, 2}, 5), refine_tris(mesh, SplitAll{}, 3)}) {
            for (const auto& e : r.errors)
                UNSCOPED_INFO(e);
            REQUIRE(r.ok());
            CHECK(r.leaves > mesh.tris.size());
        }
    }
}
