// Tests of stream/smooth_mesh.h and `tetstream smooth`: the input's
// vertices stay bit for bit, so does every vertex on an edge of its input
// tetrahedron; a vertex on the box's boundary stays on it; the smoothed
// leaves verify against the input and pass the independent conformity
// check; the 1st-percentile radius ratio improves and the worst does not
// get worse; the result is the same on any thread count and for a dataset;
// misuse is a clear error that writes nothing.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <limits>
#include <unordered_map>

#include "stream_check.h"
#include "tetstream/stream/smooth_mesh.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

SmoothReport smooth(const std::string& in, const fs::path& out, unsigned threads, unsigned iterations = 3) {
    SmoothOptions o;
    o.input = in;
    o.output = out.string();
    o.threads = threads;
    o.iterations = iterations;
    return smooth_mesh(o);
}

/// Each vertex's position by key, and whether it lies on two faces or more
/// of some origin (an edge or a corner of its input tetrahedron), from the
/// leaves' face codes, over every chunk.
struct VertexTable {
    std::unordered_map<VertexKey, Vec3, VertexKeyHash> position;
    std::unordered_map<VertexKey, std::uint32_t, VertexKeyHash> level;
    std::unordered_map<VertexKey, bool, VertexKeyHash> on_origin_edge;
    std::uint64_t disagreeing = 0;  ///< records of one key at two positions
};

VertexTable vertex_table(const std::string& path) {
    VertexTable table;
    TetsReader r(path);
    ChunkData c;
    std::unordered_map<VertexKey, std::unordered_map<std::uint64_t, unsigned>, VertexKeyHash> faces;
    for (std::uint64_t k = 0; k < r.chunk_count(); ++k) {
        r.read_chunk(k, c);
        for (const Vertex& v : c.vertices) {
            const auto [it, fresh] = table.position.try_emplace(v.key, v.position);
            table.disagreeing += !fresh && it->second != v.position;
            table.level[v.key] = v.level;
        }
        for (const TetRecord& t : c.tets)
            for (int f = 0; f < 4; ++f) {
                const unsigned code = t.faces >> (4 * f) & 0xFu;
                if (code == kInteriorFace) continue;
                for (const std::uint8_t corner : kTetFaceCorners[f])
                    faces[c.vertices[t.v[corner]].key][c.source_chunk << 32 | t.origin] |= 1u << code;
            }
    }
    for (const auto& [key, origins] : faces)
        for (const auto& [origin, bits] : origins)
            if (std::popcount(bits) >= 2) table.on_origin_edge[key] = true;
    return table;
}

}  // namespace

TEST_CASE("smooth_mesh: input vertices and edges stay, the boundary stays, the leaves verify and get better",
          "[stream][smooth_mesh]") {
    const auto dir = test::work_dir("smooth_mesh");
    const test::RefinedBox box = test::refined_box(dir, 0.02);
    REQUIRE(TetsReader(box.leaves).chunk_count() > 20);
    const SmoothReport r = smooth(box.leaves, dir / "smooth.tets", 2);
    CHECK(r.leaves == TetsReader(box.leaves).summary().tet_count);
    CHECK(r.free_vertices > 0);
    CHECK(r.face_vertices > 0);
    CHECK(r.moved.size() == 3);
    CHECK(r.moved.back() > 0);
    CHECK(r.passes == 1 + 2 * 3);
    // Better where it matters; the worst leaf never worse (no leaf drops
    // below the worst of the stars it is in).
    CHECK(r.after.p1 > r.before.p1);
    CHECK(r.after.worst >= r.before.worst);
    const VerifyReport v = test::require_verified((dir / "smooth.tets").string(), box.box);
    CHECK(v.radius_ratio_p1 == Approx(r.after.p1).epsilon(0.02));

    const VertexTable before = vertex_table(box.leaves), after = vertex_table((dir / "smooth.tets").string());
    CHECK(after.disagreeing == 0);  // one position a key in every chunk
    REQUIRE(after.position.size() == before.position.size());
    std::size_t moved = 0, input_vertices = 0, edge_vertices = 0;
    for (const auto& [key, p] : before.position) {
        const Vec3& q = after.position.at(key);
        if (before.level.at(key) == 0) {
            ++input_vertices;
            CHECK(q == p);
        } else if (before.on_origin_edge.count(key)) {
            ++edge_vertices;
            CHECK(q == p);
        }
        for (int a = 0; a < 3; ++a)
            if (p[a] == 0.0 || p[a] == 1.0) CHECK(std::abs(q[a] - p[a]) < 1e-15);
        moved += q != p;
    }
    CHECK(input_vertices == 7 * 7 * 7);
    CHECK(edge_vertices > 0);
    CHECK(moved > before.position.size() / 4);
    // export numbers points by key and refuses one key at two positions.
    const test::Run e = test::run(test::cli() + " export " + (dir / "smooth.tets").string() + " -o " +
                                  (dir / "smooth.vtu").string() + " --quiet");
    INFO(e.output);
    CHECK(e.status == 0);
}

TEST_CASE("smooth_mesh: the same leaves on 1 and 2 threads, and for a dataset in shards",
          "[stream][smooth_mesh][dataset]") {
    const auto dir = test::work_dir("smooth_mesh_same");
    const test::RefinedBox box = test::refined_box(dir, 0.03);
    smooth(box.leaves, dir / "one.tets", 1, 2);
    smooth(box.leaves, dir / "two.tets", 2, 2);
    const std::string digest = test::content_digest((dir / "one.tets").string());
    CHECK(digest != test::content_digest(box.leaves));
    CHECK(test::content_digest((dir / "two.tets").string()) == digest);
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    for (const char* shard : {"1/2", "0/2"})
        REQUIRE(test::run(cli + " refine box.tets -o ds --min-length 0.03 --quiet --shard " + shard).status == 0);
    smooth((dir / "ds").string(), dir / "ds.tets", 2, 2);
    CHECK(test::content_digest((dir / "ds.tets").string()) == digest);
}

TEST_CASE("smooth_mesh: settings that make no sense, an input mesh, a damaged file: named, nothing written",
          "[stream][smooth_mesh]") {
    const auto dir = test::work_dir("smooth_mesh_errors");
    const test::RefinedBox box = test::refined_box(dir, 0.05);
    const auto out = dir / "out.tets";
    const auto fails = [&](SmoothOptions o, const std::string& message) {
        o.output = out.string();
        try {
            smooth_mesh(o);
            FAIL("no error");
        } catch (const Error& e) {
            CHECK_THAT(e.what(), Catch::Contains(message));
        }
        CHECK_FALSE(fs::exists(out));
    };
    SmoothOptions o;
    o.input = box.leaves;
    o.iterations = 0;
    fails(o, "at least one iteration");
    o.iterations = 2;
    o.input = box.box;
    fails(o, "an input mesh, not leaves");
    fs::copy_file(box.leaves, dir / "cut.tets");
    fs::resize_file(dir / "cut.tets", fs::file_size(dir / "cut.tets") - 100);
    o.input = (dir / "cut.tets").string();
    fails(o, "cut.tets");
    for (const auto& e : fs::directory_iterator(dir))
        CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
}

TEST_CASE("cli: smooth reports the quality before and after, as the guide shows, misuse is refused",
          "[stream][cli][smooth_mesh]") {
    const auto dir = test::work_dir("cli_smooth");
    test::refined_box(dir, 0.03);
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    const test::Run r = test::run(cli + " smooth leaves.tets -o smooth.tets --iterations 2 --report smooth.json");
    INFO(r.output);
    REQUIRE(r.status == 0);
    CHECK_THAT(r.output, Catch::Contains("smoothed 2 times") && Catch::Contains("1st percentile"));
    std::ifstream report(dir / "smooth.json");
    const std::string json((std::istreambuf_iterator<char>(report)), std::istreambuf_iterator<char>());
    CHECK_THAT(json, Catch::Contains("\"radius_ratio_after\"") && Catch::Contains("\"face_vertices\""));
    const test::Run v = test::run(cli + " verify smooth.tets --input box.tets");
    INFO(v.output);
    CHECK(v.status == 0);
    for (const auto& [args, message] :
         {std::pair<std::string, std::string>{" leaves.tets -o leaves.tets", "leaves.tets"},
          {" leaves.tets -o s.vtu", ".tets"},
          {" leaves.tets -o s.tets --iterations 0", "--iterations"},
          {" leaves.tets -o s.tets --iterations nan", "--iterations"},
          {" box.tets -o s.tets", "an input mesh"},
          {" missing.tets -o s.tets", "missing.tets"}}) {
        const test::Run bad = test::run(cli + " smooth" + args);
        INFO(args << ": " << bad.output);
        CHECK(bad.status != 0);
        CHECK_THAT(bad.output, Catch::Contains(message));
    }
    CHECK_FALSE(fs::exists(dir / "s.tets"));
    CHECK_FALSE(fs::exists(dir / "s.vtu"));
}
