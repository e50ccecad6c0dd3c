// Quality under repeated uniform refinement (configuration 6's diagonal).
#include <catch2/catch.hpp>

#include "tetstream/core/refine.h"

using namespace tetstream;

namespace {
struct Worst {
    double worst = 1.0, sum = 0.0;
    std::uint64_t n = 0;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        const double q = radius_ratio(a.position, b.position, c.position, d.position);
        worst = std::min(worst, q);
        sum += q;
        ++n;
    }
};

std::vector<double> worst_per_level(const std::array<Vec3, 4>& p, OctahedronDiagonal diagonal) {
    std::vector<double> out;
    const std::array<Vertex, 4> t{make_input_vertex(p[0], 0), make_input_vertex(p[1], 1), make_input_vertex(p[2], 2),
                                  make_input_vertex(p[3], 3)};
    for (std::uint32_t level = 1; level <= 5; ++level) {
        RefineLimits limits;
        limits.max_level = level;
        limits.octahedron_diagonal = diagonal;
        TetRefiner refiner(limits);
        SplitAll all;
        Worst w;
        refiner.refine(t, all, w);
        REQUIRE(w.n == (std::uint64_t(1) << (3 * level)));
        out.push_back(w.worst);
    }
    return out;
}
}  // namespace

TEST_CASE("quality: the shortest octahedron diagonal keeps the worst shape bounded", "[core][quality]") {
    const std::array<std::array<Vec3, 4>, 2> shapes{
        {{{{0, 0, 0}, {1, 1, 0}, {0, 1, 1}, {1, 0, 1}}}, {{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {1, 1, 1}}}}};
    for (const auto& p : shapes) {
        const auto shortest = worst_per_level(p, OctahedronDiagonal::shortest);
        const auto fixed = worst_per_level(p, OctahedronDiagonal::first);
        // Settles: from level 2 on the worst ratio no longer falls.
        for (int l = 2; l < 5; ++l)
            CHECK(shortest[l] >= shortest[1] * (1 - 1e-12));
        // A fixed diagonal keeps falling and ends well below.
        CHECK(fixed[4] < fixed[2]);
        CHECK(fixed[4] < 0.8 * shortest[4]);
    }
}
