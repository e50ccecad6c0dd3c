// Tests of stream/mesh_chunker.h (the chunker of gen box and import) and
// stream/vertex_numbering.h (cross-chunk vertex numbering).
#include <catch2/catch.hpp>

#include <filesystem>
#include <set>

#include "stream_check.h"
#include "tetstream/core/kuhn_box.h"
#include "tetstream/stream/mesh_chunker.h"
#include "tetstream/stream/vertex_numbering.h"

using namespace tetstream;
using tetstream::test::work_dir;

namespace {

/// Two unit tetrahedra sharing the face (0, 1, 2) of global nodes 0..4,
/// one per chunk, each chunk naming its nodes by global number.
std::string two_chunk_mesh(const std::string& name) {
    const std::array<Vec3, 5> node{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, -1}}};
    const std::array<std::array<std::uint64_t, 4>, 2> tet{{{0, 1, 2, 3}, {0, 2, 1, 4}}};
    const std::string path = (work_dir(name) / "two.tets").string();
    MeshChunkWriter out(path, "test", 2, {}, "test");
    for (const auto& t : tet) {
        out.begin_chunk();
        std::array<std::uint32_t, 4> local{};
        for (int c = 0; c < 4; ++c)
            local[c] = out.intern(t[c], [&] { return make_input_vertex(node[t[c]], t[c]); });
        // The same node twice in a chunk is one vertex.
        REQUIRE(out.intern(t[0], [&]() -> Vertex { FAIL("interned twice"); return {}; }) == local[0]);
        out.add_tet(local);
        out.end_chunk();
    }
    out.finish();
    return path;
}

}  // namespace

TEST_CASE("the chunker numbers each chunk's vertices locally, once each", "[mesh_chunker]") {
    const std::string path = two_chunk_mesh("chunker_two");
    TetsReader in(path);
    REQUIRE(in.chunk_count() == 2);
    ChunkData c;
    for (std::uint64_t k = 0; k < 2; ++k) {
        in.read_chunk(k, c);
        CHECK(c.source_chunk == k);
        REQUIRE(c.vertices.size() == 4);
        REQUIRE(c.tets.size() == 1);
        CHECK(c.tets[0].v == std::array<std::uint32_t, 4>{0, 1, 2, 3});
        CHECK(c.tets[0].origin == 0);
        CHECK(c.tets[0].faces == kOwnFaces);
    }
}

TEST_CASE("the chunker's Hilbert order keeps neighbours near", "[mesh_chunker]") {
    // The curve visits every cell of a 4^3 grid once, each step to a face neighbour.
    std::vector<std::pair<std::uint64_t, std::array<std::uint32_t, 3>>> cells;
    for (std::uint32_t x = 0; x < 4; ++x)
        for (std::uint32_t y = 0; y < 4; ++y)
            for (std::uint32_t z = 0; z < 4; ++z)
                cells.push_back({hilbert_index({x << 19, y << 19, z << 19}), {x, y, z}});
    std::sort(cells.begin(), cells.end());
    std::set<std::uint64_t> distinct;
    for (const auto& c : cells)
        distinct.insert(c.first);
    REQUIRE(distinct.size() == 64);
    for (std::size_t i = 1; i < cells.size(); ++i) {
        int steps = 0;
        for (int a = 0; a < 3; ++a)
            steps += std::abs(int(cells[i].second[a]) - int(cells[i - 1].second[a]));
        CHECK(steps == 1);
    }
}

TEST_CASE("cross-chunk numbering gives a vertex shared by two chunks one number", "[vertex_numbering]") {
    const std::string path = two_chunk_mesh("numbering_two");
    TetsReader in(path);
    CrossChunkNumbering numbering(path);
    ChunkData c;
    std::vector<std::vector<std::uint64_t>> global(2);
    std::vector<Vec3> new_points;
    for (std::uint64_t k = 0; k < 2; ++k) {
        in.read_chunk(k, c);
        numbering.number(c, k, global[k], [&](std::size_t i) { new_points.push_back(c.vertices[i].position); });
    }
    // Five distinct nodes; the shared face's three numbered once.
    CHECK(numbering.point_count() == 5);
    REQUIRE(new_points.size() == 5);
    CHECK(new_points[4] == Vec3{0, 0, -1});  // in order of their numbers
    CHECK(numbering.shared_points() == 3);
    CHECK(global[0] == std::vector<std::uint64_t>{0, 1, 2, 3});
    // Chunk 1 holds nodes 0, 2, 1, 4: the first three are chunk 0's.
    CHECK(global[1] == std::vector<std::uint64_t>{0, 2, 1, 4});
}

TEST_CASE("cross-chunk numbering refuses one key at two positions", "[vertex_numbering]") {
    const std::string path = two_chunk_mesh("numbering_collision");
    TetsReader in(path);
    CrossChunkNumbering numbering(path);
    ChunkData c;
    std::vector<std::uint64_t> global;
    in.read_chunk(0, c);
    numbering.number(c, 0, global, [](std::size_t) {});
    in.read_chunk(1, c);
    c.vertices[0].position[0] = 0.5;  // node 0's key, another place
    REQUIRE_THROWS_WITH(numbering.number(c, 1, global, [](std::size_t) {}),
                        Catch::Contains(path) && Catch::Contains("chunk 1, vertex 0") &&
                            Catch::Contains("two points share a key"));
}
