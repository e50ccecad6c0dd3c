// Tests of core/vertex.h: canonical identity and bit-identical midpoints.
#include <catch2/catch.hpp>
#include <random>
#include <unordered_set>

#include "mesh_check.h"
#include "tetstream/core/criterion.h"
#include "tetstream/core/edge_order.h"
#include "tetstream/core/vertex.h"

using namespace tetstream;

namespace {
Vertex random_vertex(std::mt19937_64& rng, std::uint64_t id) {
    std::uniform_real_distribution<double> u(-10.0, 10.0);
    Vertex v = make_input_vertex({u(rng), u(rng), u(rng)}, id, static_cast<std::uint32_t>(rng() % 5));
    v.input_faces = static_cast<std::uint32_t>(rng() & 15u);
    return v;
}
}  // namespace

TEST_CASE("vertex: midpoints are bit-identical whichever endpoint comes first", "[core][vertex]") {
    std::mt19937_64 rng(7);
    for (int i = 0; i < 10000; ++i) {
        const Vertex a = random_vertex(rng, 2 * i), b = random_vertex(rng, 2 * i + 1);
        Vertex ab, ba;
        make_midpoint(a, b, ab);
        make_midpoint(b, a, ba);
        REQUIRE(std::memcmp(ab.position.data(), ba.position.data(), sizeof ab.position) == 0);
        REQUIRE(ab.key == ba.key);
        REQUIRE(ab.level == std::max(a.level, b.level) + 1);
        REQUIRE(ab.input_faces == (a.input_faces & b.input_faces));
        const Vec3 m = midpoint_position(b, a);
        REQUIRE(std::memcmp(m.data(), ab.position.data(), sizeof m) == 0);
        const double l1 = squared_length(a, b), l2 = squared_length(b, a);
        REQUIRE(std::memcmp(&l1, &l2, sizeof l1) == 0);
    }
}

TEST_CASE("vertex: identities are distinct across inputs and derived midpoints", "[core][vertex]") {
    std::unordered_set<std::uint64_t> lo_words;
    std::unordered_set<std::uint64_t> hi_words;
    std::vector<VertexKey> keys;
    for (std::uint64_t i = 0; i < 2000; ++i)
        keys.push_back(input_vertex_key(i));
    // Midpoints of all pairs among the first 600 inputs, and midpoints of those with inputs.
    const std::size_t inputs = keys.size();
    for (std::size_t i = 0; i < 600; ++i)
        for (std::size_t j = i + 1; j < 600; ++j) {
            const VertexKey& a = keys[i];
            const VertexKey& b = keys[j];
            keys.push_back(a < b ? midpoint_key(a, b) : midpoint_key(b, a));
        }
    for (std::size_t i = inputs; i < inputs + 50000; ++i) {
        const VertexKey& a = keys[i];
        const VertexKey& b = keys[i % inputs];
        keys.push_back(a < b ? midpoint_key(a, b) : midpoint_key(b, a));
    }
    for (const VertexKey& k : keys) {
        lo_words.insert(k.lo);
        hi_words.insert(k.hi);
    }
    // Even each 64-bit half alone is collision-free at this size.
    CHECK(lo_words.size() == keys.size());
    CHECK(hi_words.size() == keys.size());
}

TEST_CASE("vertex: the key order is a strict total order", "[core][vertex]") {
    std::mt19937_64 rng(3);
    std::vector<VertexKey> k;
    for (int i = 0; i < 200; ++i)
        k.push_back({rng() % 4, rng() % 4});  // many equal words
    for (const auto& a : k)
        for (const auto& b : k) {
            const bool lt = a < b, gt = b < a, eq = a == b;
            REQUIRE(int(lt) + int(gt) + int(eq) == 1);
        }
}
