// Tests of core/edge_order.h: a strict total order even where lengths tie.
#include <catch2/catch.hpp>
#include <random>

#include "tetstream/core/edge_order.h"

using namespace tetstream;

TEST_CASE("edge_order: strict and total on edges with many equal lengths", "[core][edge_order]") {
    // Points of a unit grid: many edges have bit-equal squared lengths.
    std::vector<Vertex> v;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 2; ++k)
                v.push_back(make_input_vertex({double(i), double(j), double(k)}, v.size()));
    std::vector<EdgeRank> edges;
    for (std::size_t a = 0; a < v.size(); ++a)
        for (std::size_t b = a + 1; b < v.size(); ++b)
            edges.push_back(edge_rank(v[b], v[a]));
    int ties = 0;
    for (const auto& x : edges)
        for (const auto& y : edges) {
            const bool same = x.lo == y.lo && x.hi == y.hi;
            if (!same && x.squared_length == y.squared_length) ++ties;
            REQUIRE(shorter(x, y) + shorter(y, x) + int(same) == 1);  // exactly one holds
        }
    CHECK(ties > 1000);
    // Transitivity on a sample of triples.
    std::mt19937_64 rng(5);
    for (int i = 0; i < 20000; ++i) {
        const auto& a = edges[rng() % edges.size()];
        const auto& b = edges[rng() % edges.size()];
        const auto& c = edges[rng() % edges.size()];
        if (shorter(a, b) && shorter(b, c)) REQUIRE(shorter(a, c));
    }
}

TEST_CASE("edge_order: rank does not depend on endpoint order", "[core][edge_order]") {
    const Vertex a = make_input_vertex({0.1, 0.2, 0.3}, 11), b = make_input_vertex({1.7, -0.2, 0.9}, 4);
    const EdgeRank x = edge_rank(a, b), y = edge_rank(b, a);
    CHECK(x.squared_length == y.squared_length);
    CHECK(x.lo == y.lo);
    CHECK(x.hi == y.hi);
    CHECK(x.lo < x.hi);
}
