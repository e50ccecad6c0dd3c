// Tests of stream/refine_job.h (the pipeline) and stream/mesh_jobs.h's
// gen box and verify: conformity, determinism, bounded pieces, errors.
#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>

#include "stream_check.h"
#include "tetstream/criteria/field_criterion.h"
#include "tetstream/criteria/grid_set.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/refine_job.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

RefineJobResult refine_box_job(const std::string& in, const std::string& out, unsigned threads, double h,
                               std::uint64_t first = 0, std::uint64_t end = ~std::uint64_t(0)) {
    RefineJobOptions o;
    o.input = in;
    o.output = out;
    o.threads = threads;
    o.limits.min_length = h;
    o.first_chunk = first;
    o.end_chunk = end;
    return run_refine_job(o);
}

VerifyReport verify(const std::string& leaves, const std::string& input, std::uint64_t first = 0,
                    std::uint64_t end = ~std::uint64_t(0)) {
    VerifyOptions o;
    o.input = leaves;
    o.reference = input;
    o.first_chunk = first;
    o.end_chunk = end;
    return verify_mesh(o);
}

bool any_error_contains(const VerifyReport& r, const std::string& text) {
    return std::any_of(r.errors.begin(), r.errors.end(),
                       [&](const std::string& e) { return e.find(text) != std::string::npos; });
}

void require_ok(const VerifyReport& r) {
    for (const auto& e : r.errors)
        UNSCOPED_INFO(e);
    REQUIRE(r.ok);
}

}  // namespace

TEST_CASE("refine_job: a generated box conforms and refines to conforming leaves", "[stream][refine_job]") {
    const auto dir = test::work_dir("refine_job_box");
    const std::string box = test::box_file(dir, 6, 0.12, 200, 7);
    {
        TetsReader r(box);
        CHECK(r.summary().tet_count == 6 * 216);
        CHECK(r.chunk_count() > 4);
        CHECK(r.summary().volume == Approx(1.0).epsilon(1e-14));
    }
    const std::string leaves = (dir / "leaves.tets").string();
    const RefineJobResult result = refine_box_job(box, leaves, 2, 0.04);
    CHECK(result.counters.leaves > 20 * 6 * 216 / 10);
    const VerifyReport v = test::require_verified(leaves, box);  // and the independent checker agrees
    CHECK(v.leaves == result.counters.leaves);
    CHECK(v.boundary_faces > 0);
    CHECK(v.boundary_area == Approx(6.0).epsilon(1e-12));
    CHECK(v.volume == Approx(1.0).epsilon(1e-12));

    // The leaves refine again (levels carry over), and still conform.
    const std::string again = (dir / "again.tets").string();
    refine_box_job(leaves, again, 2, 0.02);
    test::require_verified(again, leaves);
}

TEST_CASE("refine_job: the content is the same for any thread count and any chunk split", "[stream][refine_job]") {
    const auto dir = test::work_dir("refine_job_determinism");
    const std::string box = test::box_file(dir, 7, 0.1, 300, 7);
    const auto one = refine_box_job(box, (dir / "t1.tets").string(), 1, 0.03);
    const auto two = refine_box_job(box, (dir / "t2.tets").string(), 2, 0.03);
    const auto four = refine_box_job(box, (dir / "t4.tets").string(), 4, 0.03);
    CHECK(one.output.digest == two.output.digest);
    CHECK(one.output.digest == four.output.digest);
    CHECK(one.output.volume == two.output.volume);
    // Chunk by chunk, byte for byte.
    TetsReader a((dir / "t1.tets").string()), b((dir / "t2.tets").string());
    REQUIRE(a.chunk_count() == b.chunk_count());
    for (std::uint64_t k = 0; k < a.chunk_count(); ++k)
        CHECK(a.index()[k].checksum == b.index()[k].checksum);

    const std::uint64_t chunks = TetsReader(box).chunk_count();
    const std::uint64_t middle = chunks / 2;
    const auto low = refine_box_job(box, (dir / "low.tets").string(), 2, 0.03, 0, middle);
    const auto high = refine_box_job(box, (dir / "high.tets").string(), 2, 0.03, middle);
    CHECK(low.input_chunks + high.input_chunks == chunks);
    CHECK(low.output.digest + high.output.digest == one.output.digest);
    CHECK(low.counters.leaves + high.counters.leaves == one.counters.leaves);
    // Each middle verifies against the part of the input it covers, and
    // fails against the whole: it covers only middle of it.
    require_ok(verify((dir / "low.tets").string(), box, 0, middle));
    require_ok(verify((dir / "high.tets").string(), box, middle));
    const VerifyReport partial = verify((dir / "low.tets").string(), box);
    CHECK_FALSE(partial.ok);
    REQUIRE_FALSE(partial.errors.empty());
    CHECK_THAT(partial.errors[0], Catch::Contains("input chunk " + std::to_string(middle) + " has no leaves"));
    CHECK(partial.covered_tets < TetsReader(box).summary().tet_count);
}

TEST_CASE("refine_job: verify proves coverage and refuses two points under one key, and export refuses them too",
          "[stream][refine_job][reliability]") {
    const auto dir = test::work_dir("refine_job_coverage");
    const std::string box = test::box_file(dir, 6, 0.12, 200, 7);
    const std::string leaves = (dir / "leaves.tets").string();
    refine_box_job(box, leaves, 2, 0.05);
    require_ok(verify(leaves, box));
    // Copies of the leaves with one change, checksums valid.
    auto copy = [&](const std::string& name, auto&& change) {
        TetsReader in(leaves);
        TetsHeader header = in.header();
        TetsWriter out((dir / name).string(), header);
        ChunkData c;
        for (std::uint64_t k = 0; k < in.chunk_count(); ++k) {
            in.read_chunk(k, c);
            if (change(c)) out.append_chunk(c);
        }
        out.finish(in.summary().source_chunk_count);
        return (dir / name).string();
    };
    const std::string without3 = copy("without3.tets", [](ChunkData& c) { return c.source_chunk != 3; });
    const VerifyReport missing = verify(without3, box);
    CHECK_FALSE(missing.ok);
    REQUIRE_FALSE(missing.errors.empty());
    CHECK_THAT(missing.errors[0], Catch::Contains("input chunk 3 has no leaves"));
    // One leaf fewer: its input tetrahedron is not covered.
    bool dropped = false;
    const std::string fewer = copy("fewer.tets", [&](ChunkData& c) {
        if (!dropped && c.tets.size() > 1) {
            c.tets.pop_back();
            dropped = true;
        }
        return true;
    });
    const VerifyReport hole = verify(fewer, box);
    CHECK_FALSE(hole.ok);
    CHECK(any_error_contains(hole, "its leaves have volume"));
    // Every vertex of source chunk 0 moved by 0.01, keys kept.
    const std::string moved = copy("moved.tets", [](ChunkData& c) {
        if (c.source_chunk == 0)
            for (Vertex& v : c.vertices)
                v.position[0] += 0.01;
        return true;
    });
    const VerifyReport shifted = verify(moved, box);
    CHECK_FALSE(shifted.ok);
    CHECK(any_error_contains(shifted, "two vertices share a key"));
    ExportOptions e;
    e.input = moved;
    e.output = (dir / "moved.vtu").string();
    CHECK_THROWS_WITH(export_mesh(e), Catch::Contains("two points share a key"));
    CHECK_FALSE(std::filesystem::exists(e.output));
}

TEST_CASE("refine_job: breadth-first writes the depth-first file, byte for byte, on any budget, threads and range",
          "[stream][refine_job][breadth_first]") {
    const auto dir = test::work_dir("refine_job_breadth_first");
    const std::string box = test::box_file(dir, 7, 0.1, 300, 7);
    const std::string depth_file = (dir / "depth.tets").string();
    const auto depth = refine_box_job(box, depth_file, 2, 0.03);
    const std::uint64_t chunks = TetsReader(box).chunk_count();
    for (const std::uint32_t budget : {64u, 1u << 18})
        for (const unsigned threads : {1u, 2u}) {
            INFO("budget " << budget << ", threads " << threads);
            RefineJobOptions o;
            o.input = box;
            o.output = (dir / ("breadth" + std::to_string(budget) + "_" + std::to_string(threads) + ".tets")).string();
            o.threads = threads;
            o.limits.min_length = 0.03;
            o.traversal = Traversal::breadth_first;
            o.breadth_first.max_elements = budget;
            const RefineJobResult r = run_refine_job(o);
            CHECK(r.output.digest == depth.output.digest);
            CHECK(r.counters.leaves == depth.counters.leaves);
            CHECK(r.counters.splits == depth.counters.splits);
            // The sphere is cheaper than a cache: depth-first asks it
            // about every edge it decides, breadth-first once an edge (on a
            // budget of 64 most of the work is depth-first again).
            if (budget > 64) CHECK(r.counters.evaluations < depth.counters.evaluations / 2);
            CHECK((r.counters.depth_first_elements > 0) == (budget == 64));
            CHECK(r.counters.max_elements <= budget);
            TetsReader a(depth_file), b(o.output);
            REQUIRE(a.chunk_count() == b.chunk_count());
            for (std::uint64_t k = 0; k < a.chunk_count(); ++k)
                CHECK(a.index()[k].checksum == b.index()[k].checksum);
            // And a range of chunks: its pieces of the same file.
            o.first_chunk = chunks / 2;
            o.output = (dir / "half.tets").string();
            const RefineJobResult upper = run_refine_job(o);
            const auto high = refine_box_job(box, (dir / "high.tets").string(), 1, 0.03, chunks / 2);
            CHECK(upper.output.digest == high.output.digest);
        }
}

TEST_CASE("refine_job: one exploding tetrahedron streams out in bounded pieces", "[stream][refine_job]") {
    const auto dir = test::work_dir("refine_job_explosion");
    const std::string box = test::box_file(dir, 1, 0.0, 6, 7);  // six tetrahedra, one per chunk
    const std::string small = (dir / "small.tets").string(), big = (dir / "big.tets").string();
    RefineJobOptions o;
    o.input = box;
    o.output = small;
    o.threads = 2;
    o.limits.min_length = 0.03;
    o.sphere.radius = 0.35;
    o.piece_bytes = 1 << 16;
    const RefineJobResult r = run_refine_job(o);
    o.output = big;
    o.piece_bytes = 64u << 20;
    const RefineJobResult whole = run_refine_job(o);
    CHECK(r.counters.leaves == whole.counters.leaves);
    CHECK(r.counters.leaves > 20000);
    CHECK(r.flushed_pieces > 10);
    CHECK(whole.flushed_pieces == 0);
    TetsReader reader(small);
    for (const ChunkEntry& e : reader.index())
        CHECK(e.bytes <= (1u << 16) + 4 * 56 + 24 + kChunkHeaderBytes);
    test::require_verified(small, box);
    CHECK(verify(small, box).volume == Approx(verify(big, box).volume).epsilon(1e-14));
}

TEST_CASE("refine_job: bad input stops the job with a clear error and no output", "[stream][refine_job]") {
    const auto dir = test::work_dir("refine_job_errors");
    // A mesh with one inverted tetrahedron in chunk 1.
    const std::string mesh = (dir / "inverted.tets").string();
    {
        TetsWriter w(mesh, TetsHeader{});
        for (std::uint64_t k = 0; k < 2; ++k) {
            ChunkData c;
            c.source_chunk = k;
            c.vertices = {make_input_vertex({0, 0, 0}, 4 * k), make_input_vertex({1, 0, 0}, 4 * k + 1),
                          make_input_vertex({0, 1, 0}, 4 * k + 2), make_input_vertex({0, 0, 1}, 4 * k + 3)};
            c.tets = {{{0, 1, 2, 3}, 0, kOwnFaces}, {{0, 2, 1, 3}, 1, kOwnFaces}};
            if (k == 0) c.tets.pop_back();
            w.append_chunk(c);
        }
        w.finish();
    }
    const std::string out = (dir / "out.tets").string();
    CHECK_THROWS_WITH(refine_box_job(mesh, out, 2, 0.1), Catch::Contains(mesh) && Catch::Contains("chunk 1") &&
                                                             Catch::Contains("tetrahedron 1") &&
                                                             Catch::Contains("inverted"));
    RefineJobOptions breadth;
    breadth.input = mesh;
    breadth.output = out;
    breadth.limits.min_length = 0.1;
    breadth.traversal = Traversal::breadth_first;
    CHECK_THROWS_WITH(run_refine_job(breadth), Catch::Contains(mesh) && Catch::Contains("chunk 1") &&
                                                   Catch::Contains("tetrahedron 1") && Catch::Contains("inverted"));
    CHECK_FALSE(fs::exists(out));
    CHECK_FALSE(fs::exists(out + ".partial"));
    CHECK_THROWS_AS(refine_box_job((dir / "missing.tets").string(), out, 1, 0.1), IoError);
}

TEST_CASE("refine_job: verify finds cracks, inverted leaves and lost volume", "[stream][refine_job]") {
    const auto dir = test::work_dir("refine_job_verify_negative");
    const std::string box = test::box_file(dir, 2, 0.0, 12, 7);
    // Leaves from a box refined with two different criteria in two halves:
    // chunk 0 by one sphere, the rest by another; the shared faces crack.
    const std::string a = (dir / "a.tets").string(), b = (dir / "b.tets").string();
    RefineJobOptions o;
    o.input = box;
    o.threads = 1;
    o.limits.min_length = 0.1;
    o.output = a;
    o.end_chunk = 1;
    run_refine_job(o);
    o.output = b;
    o.first_chunk = 1;
    o.end_chunk = ~std::uint64_t(0);
    o.sphere.radius = 0.21;
    run_refine_job(o);
    // Splice: chunks of a, then those of b, into one file.
    const std::string cracked = (dir / "cracked.tets").string();
    {
        TetsReader ra(a), rb(b);
        TetsHeader h = ra.header();
        TetsWriter w(cracked, h);
        ChunkData c;
        for (std::uint64_t k = 0; k < ra.chunk_count(); ++k) {
            ra.read_chunk(k, c);
            w.append_chunk(c);
        }
        for (std::uint64_t k = 0; k < rb.chunk_count(); ++k) {
            rb.read_chunk(k, c);
            w.append_chunk(c);
        }
        w.finish();
    }
    const VerifyReport r = verify(cracked, box);
    CHECK_FALSE(r.ok);
    REQUIRE_FALSE(r.errors.empty());
    CHECK_THAT(r.errors[0], Catch::Contains("crack") || Catch::Contains("no twin"));
    // The CLI says so and exits non-zero.
    const auto cli = test::run(test::cli() + " verify " + cracked + " --input " + box);
    CHECK(cli.status != 0);
    CHECK_THAT(cli.output, Catch::Contains("verify: FAILED") && Catch::Contains("chunk"));

    // An inverted leaf.
    const std::string flipped = (dir / "flipped.tets").string();
    {
        TetsReader ra(a);
        TetsWriter w(flipped, ra.header());
        ChunkData c;
        for (std::uint64_t k = 0; k < ra.chunk_count(); ++k) {
            ra.read_chunk(k, c);
            if (k == 0) std::swap(c.tets[3].v[0], c.tets[3].v[1]);
            w.append_chunk(c);
        }
        w.finish();
    }
    const VerifyReport f = verify(flipped, box);
    CHECK_FALSE(f.ok);
    CHECK(f.inverted == 1);
}

TEST_CASE("refine_job: --split inner finds small spheres no edge crosses, in a tetrahedron and across a chunk seam",
          "[stream][refine_job][inner_points]") {
    const auto dir = test::work_dir("refine_job_inner_points");
    // 384 Kuhn tetrahedra in 8 chunks. One sphere inside a tetrahedron; one
    // about the centroid of a face between tetrahedra 43 and 128, of other
    // chunks. Both are far smaller than the cells, and no edge crosses them.
    const std::string box = test::box_file(dir, 4, 0.0, 96, 7);
    REQUIRE(TetsReader(box).chunk_count() == 8);
    const Vec3 inside{0.1875, 0.125, 0.0625}, seam{1.0 / 3.0, 0.5, 5.0 / 12.0};
    auto grids = std::make_shared<GridSet>();
    grids->add(make_sphere_level_set({inside[0], inside[1], inside[2]}, 0.02, 0.004, 3.0, "inside"));
    grids->add(make_sphere_level_set({seam[0], seam[1], seam[2]}, 0.015, 0.003, 3.0, "seam"));
    const auto run = [&](const std::string& name, bool inner, unsigned threads, std::uint64_t first = 0,
                         std::uint64_t end = ~std::uint64_t(0)) {
        RefineJobOptions o;
        o.input = box;
        o.output = (dir / name).string();
        o.grids = grids;
        o.threads = threads;
        o.limits.min_length = 0.005;  // the command line's default for a unit box
        o.split_rules = {"crossing@inside", "crossing@seam"};
        if (inner) o.split_rules.push_back("inner");
        o.first_chunk = first;
        o.end_chunk = end;
        return run_refine_job(o);
    };
    const RefineJobResult edges = run("edges.tets", false, 2);
    CHECK(edges.counters.leaves == 384);  // the edges see nothing
    const RefineJobResult found = run("inner.tets", true, 2);
    CHECK(found.inner_points.inner_points >= 1);
    CHECK(found.inner_points.face_points >= 2);  // the seam's face, from both sides
    // verify and the independent check: conforming across the chunk seam.
    const VerifyReport v = test::require_verified((dir / "inner.tets").string(), box);
    CHECK(v.leaves == found.counters.leaves);
    // Leaves reach both spheres: a corner within a quarter radius of each surface.
    const test::LoadedMesh input = test::load_mesh(box);
    const std::vector<test::Leaf> leaves = test::load_leaves((dir / "inner.tets").string(), input);
    for (const auto& [center, radius] : {std::pair{inside, 0.02}, std::pair{seam, 0.015}})
        CHECK(test::nearest_corner_to_sphere(leaves, center, radius) < radius / 4);
    // Deterministic: threads and chunk ranges give the same content.
    CHECK(run("one.tets", true, 1).output.digest == found.output.digest);
    const RefineJobResult low = run("low.tets", true, 2, 0, 4), high = run("high.tets", true, 2, 4);
    CHECK(low.output.digest + high.output.digest == found.output.digest);
    // Breadth-first does not make them; an inner rule needs a level to find.
    RefineJobOptions bf;
    bf.input = box;
    bf.output = (dir / "bf.tets").string();
    bf.grids = grids;
    bf.split_rules = {"crossing@inside", "inner"};
    bf.traversal = Traversal::breadth_first;
    CHECK_THROWS_AS(run_refine_job(bf), SettingError);
    CHECK_FALSE(fs::exists(dir / "bf.tets"));
    bf.traversal = Traversal::depth_first;
    bf.split_rules = {"error:0.01@inside", "inner"};
    CHECK_THROWS_WITH(run_refine_job(bf), Catch::Contains("'inner'") && Catch::Contains("crossing or surface rule"));
    bf.split_rules = {"crossing@inside", "inner@seam"};
    CHECK_THROWS_WITH(run_refine_job(bf), Catch::Contains("on grid 'seam'"));
}

TEST_CASE(
    "refine_job: --split marks finds the same small spheres by edges alone, with the job's marks for any "
    "traversal, thread count and chunk range",
    "[stream][refine_job][edge_marks]") {
    const auto dir = test::work_dir("refine_job_edge_marks");
    const std::string box = test::box_file(dir, 4, 0.0, 96, 7);
    const Vec3 inside{0.1875, 0.125, 0.0625}, seam{1.0 / 3.0, 0.5, 5.0 / 12.0};
    auto grids = std::make_shared<GridSet>();
    grids->add(make_sphere_level_set({inside[0], inside[1], inside[2]}, 0.02, 0.004, 3.0, "inside"));
    grids->add(make_sphere_level_set({seam[0], seam[1], seam[2]}, 0.015, 0.003, 3.0, "seam"));
    const auto options = [&](Traversal traversal, unsigned threads) {
        RefineJobOptions o;
        o.input = box;
        o.grids = grids;
        o.threads = threads;
        o.traversal = traversal;
        o.limits.min_length = 0.005;
        o.split_rules = {"crossing@inside", "crossing@seam", "marks"};
        return o;
    };
    const PreparedRefineJob job = prepare_refine_job(options(Traversal::depth_first, 2));
    CHECK(job.description().mark_rounds > 2);
    CHECK(job.description().marked_edges > 12);
    CHECK(job.field_criterion()->marks() != nullptr);
    const RefineJobResult whole = run_refine_job(job, (dir / "whole.tets").string(), {});
    CHECK(whole.counters.leaves > 384 + 1000);
    CHECK(whole.inner_points.face_points + whole.inner_points.inner_points == 0);  // no Steiner point
    const VerifyReport v = test::require_verified((dir / "whole.tets").string(), box);
    CHECK(v.worst_radius_ratio > 1e-4);
    const test::LoadedMesh input = test::load_mesh(box);
    const std::vector<test::Leaf> leaves = test::load_leaves((dir / "whole.tets").string(), input);
    for (const auto& [center, radius] : {std::pair{inside, 0.02}, std::pair{seam, 0.015}})
        CHECK(test::nearest_corner_to_sphere(leaves, center, radius) < radius / 4);
    // A chunk range refines with the whole input's marks: its pieces of the same file.
    const RefineJobResult low = run_refine_job(job, (dir / "low.tets").string(), {0, 4});
    const RefineJobResult high = run_refine_job(job, (dir / "high.tets").string(), {4, 8});
    CHECK(low.output.digest + high.output.digest == whole.output.digest);
    // Another job, prepared apart, on one thread and breadth-first: the same marks, the same leaves.
    RefineJobOptions bf = options(Traversal::breadth_first, 1);
    bf.output = (dir / "bf.tets").string();
    const RefineJobResult breadth = run_refine_job(bf);
    CHECK(breadth.output.digest == whole.output.digest);
    // Not with inner points.
    RefineJobOptions both = options(Traversal::depth_first, 2);
    both.output = (dir / "both.tets").string();
    both.split_rules.push_back("inner");
    CHECK_THROWS_AS(run_refine_job(both), SettingError);
}
