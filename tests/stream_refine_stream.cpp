// Tests of stream/refine_stream.h: the streaming entry point, driven by a
// criterion of the caller's own (docs/criteria.md's worked example).
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <set>
#include <tuple>

#include "stream_check.h"
#include "tetstream/criteria/field_criterion.h"
#include "tetstream/criteria/grid_set.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/refine_job.h"
#include "tetstream/stream/refine_stream.h"

namespace fs = std::filesystem;

namespace {

// docs/criteria.md, "Writing a criterion in C++": split iff
// |f(b) - f(a)| > slope * |b - a|, f an analytic field.
struct SteepField {
    double slope2;  // slope squared
    double f(const tetstream::Vec3& x) const { return x[0] * x[0] + std::sin(8 * x[1]); }

    void sample(tetstream::Vertex& v) const { v.attributes[0] = f(v.position); }

    bool operator()(const tetstream::Vertex& a, const tetstream::Vertex& b) const {
        const double df = b.attributes[0] - a.attributes[0];
        return df * df > slope2 * tetstream::squared_length(a, b);
    }
};
static_assert(tetstream::SamplingCriterion<SteepField>);

/// A criterion that samples nothing: splits edges crossing the plane x = 0.37.
struct CrossesPlane {
    bool operator()(const tetstream::Vertex& a, const tetstream::Vertex& b) const {
        return (a.position[0] < 0.37) != (b.position[0] < 0.37);
    }
};

/// A sink of the caller's own: counts leaves and pieces, from any thread.
struct CountingPieces {
    std::atomic<std::uint64_t> leaves{0}, pieces{0};
    std::mutex mutex;
    std::uint64_t largest_vertex_count = 0;
    void append_chunk(const tetstream::ChunkData& piece) {
        leaves += piece.tets.size();
        ++pieces;
        std::lock_guard lock(mutex);
        largest_vertex_count = std::max<std::uint64_t>(largest_vertex_count, piece.vertices.size());
    }
};

tetstream::TetsHeader steep_header() {
    tetstream::TetsHeader h;
    h.kind = tetstream::TetsKind::leaves;
    h.attribute_count = 1;
    h.attribute_names[0].assign(1, 'f');  // not = "f": GCC 12 -Wrestrict false positive
    return h;
}

}  // namespace

namespace tetstream {

TEST_CASE("refine_stream: the docs' custom criterion streams a file: conforming, criterion satisfied, any threads",
          "[stream][refine_stream]") {
    const auto dir = test::work_dir("refine_stream_custom");
    const std::string box = tetstream::test::box_file(dir, 4, 0.1, 300);
    RefineLimits limits;
    limits.min_length = 0.05;
    // The criterion alone, without the shape rule (whose refusals the check
    // below could not tell from the criterion's), to a level that makes no
    // sliver.
    limits.shape_slack = kNoShapeRule;
    limits.max_level = 5;
    std::uint64_t digest = 0, leaves = 0;
    for (unsigned threads : {1u, 2u}) {
        INFO("threads " << threads);
        const std::string out = (dir / ("leaves" + std::to_string(threads) + ".tets")).string();
        TetsReader input(box);
        TetsWriter output(out, steep_header());
        StreamSettings settings;
        settings.threads = threads;
        settings.limits = limits;
        settings.attribute_count = 1;
        settings.piece_bytes = 1 << 16;  // many pieces, some flushed mid-chunk
        const StreamResult r = refine_stream(input, SteepField{0.25}, output, settings);
        const TetsSummary s = output.finish(input.chunk_count());
        CHECK(r.input_tets == input.summary().tet_count);
        CHECK(r.input_chunks == input.chunk_count());
        CHECK(r.counters.leaves == s.tet_count);
        CHECK(s.tet_count > 4 * input.summary().tet_count);
        if (threads == 1) {
            digest = s.digest;
            leaves = s.tet_count;
        }
        CHECK(s.digest == digest);
        test::require_verified(out, box);
        // Every vertex carries f, and no edge left unsplit is steep unless a
        // limit stopped it.
        TetsReader back(out);
        ChunkData c;
        std::uint64_t open_edges = 0;
        for (std::uint64_t k = 0; k < back.chunk_count(); ++k) {
            back.read_chunk(k, c);
            for (const Vertex& v : c.vertices)
                REQUIRE(v.attributes[0] == SteepField{0.25}.f(v.position));
            for (const TetRecord& t : c.tets)
                for (const auto& e : kTetEdgeCorners) {
                    const Vertex &a = c.vertices[t.v[e[0]]], &b = c.vertices[t.v[e[1]]];
                    if (squared_length(a, b) <= limits.min_length * limits.min_length ||
                        std::max(a.level, b.level) >= limits.max_level)
                        continue;
                    ++open_edges;
                    REQUIRE_FALSE(SteepField{0.25}(a, b));
                }
        }
        CHECK(open_edges > 0);
    }
    CHECK(leaves > 0);
    // Without the shape rule and to level 30 the criterion makes slivers:
    // the first unsound leaf stops the stream, named once, with its chunk
    // and tetrahedron.
    limits.max_level = 30;
    TetsReader input(box);
    CountingPieces sink;
    StreamSettings wild;
    wild.limits = limits;
    wild.attribute_count = 1;
    CHECK_THROWS_WITH(refine_stream(input, SteepField{0.25}, sink, wild),
                      Catch::StartsWith(box + ": chunk ") && Catch::Contains(", tetrahedron ") &&
                          Catch::Contains(": a leaf is degenerate") && !Catch::Contains(": tetrahedron "));
}

TEST_CASE("refine_stream: a sink of the caller's own, a criterion that samples nothing, a chunk range",
          "[stream][refine_stream]") {
    const auto dir = test::work_dir("refine_stream_sink");
    const std::string box = tetstream::test::box_file(dir, 4, 0.1, 300);
    TetsReader input(box);
    REQUIRE(input.chunk_count() >= 3);
    StreamSettings settings;
    settings.limits.max_level = 3;
    CountingPieces all;
    const StreamResult r = refine_stream(input, CrossesPlane{}, all, settings);
    CHECK(all.leaves == r.counters.leaves);
    CHECK(r.counters.leaves > input.summary().tet_count);
    // Two ranges give the leaves of the whole.
    CountingPieces low, high;
    settings.chunks = {0, 2};
    refine_stream(input, CrossesPlane{}, low, settings);
    settings.chunks = {2, ~std::uint64_t(0)};
    refine_stream(input, CrossesPlane{}, high, settings);
    CHECK(low.leaves + high.leaves == all.leaves);
    // The same leaves as the file written by the job's writer.
    const std::string out = (dir / "plane.tets").string();
    TetsHeader h;
    h.kind = TetsKind::leaves;
    TetsWriter writer(out, h);
    settings.chunks = {};
    refine_stream(input, CrossesPlane{}, writer, settings);
    CHECK(writer.finish(input.chunk_count()).tet_count == all.leaves);
    test::require_verified(out, box);
}

TEST_CASE("work_blocks: 256 tetrahedra a block, numbered over the file in chunk order, from the index alone",
          "[stream][work_blocks]") {
    std::vector<ChunkEntry> index(4);
    index[0].tet_count = 300;  // two blocks, the second of 44
    index[1].tet_count = 0;    // none
    index[2].tet_count = 256;
    index[3].tet_count = 1;
    const WorkBlocks blocks(index);
    CHECK(blocks.count() == 4);
    CHECK(blocks.chunk_count() == 4);
    CHECK(blocks.blocks_in_chunk(0) == 2);
    CHECK(blocks.blocks_in_chunk(1) == 0);
    CHECK(blocks.first_of_chunk(2) == 2);
    CHECK(blocks.first_of_chunk(4) == 4);
    CHECK(blocks.chunk_of(0) == 0);
    CHECK(blocks.chunk_of(1) == 0);
    CHECK(blocks.chunk_of(2) == 2);
    CHECK(blocks.chunk_of(3) == 3);
    CHECK_THROWS(blocks.chunk_of(4));
    CHECK(piece_sequence(0, 5) == 5);
    CHECK(piece_sequence(3, 1) == (std::uint64_t(3) << 32 | 1));
}

TEST_CASE("refine_stream: runs over any partition of the work blocks write the whole run's pieces",
          "[stream][refine_stream][work_blocks]") {
    // Blocks cut inside chunks, run in shuffled order: each run's pieces are
    // pieces of the whole run, byte for byte (the same checksums under the
    // same names), and together they are all of them.
    const auto dir = test::work_dir("refine_stream_blocks");
    const std::string box =
        tetstream::test::box_file(dir, 6, 0.1, 1000);  // 1296 tetrahedra in chunks of up to 1000: several blocks each
    TetsReader input(box);
    const WorkBlocks blocks(input.index());
    const std::uint64_t n = blocks.count();
    REQUIRE(blocks.blocks_in_chunk(0) >= 2);  // the cut at block 1 lies inside chunk 0
    std::uint64_t middle = 2;                 // and the second cut inside a later chunk
    while (middle < n && blocks.first_of_chunk(blocks.chunk_of(middle)) == middle)
        ++middle;
    REQUIRE(middle < n);
    StreamSettings settings;
    settings.limits.min_length = 0.04;
    settings.limits.max_level = 6;
    settings.attribute_count = 1;
    settings.piece_bytes = 1 << 16;  // pieces flushed inside blocks too
    auto run = [&](const std::string& name, BlockRange range, unsigned threads) {
        const std::string out = (dir / name).string();
        TetsWriter writer(out, steep_header());
        settings.blocks = range;
        settings.threads = threads;
        const StreamResult r = refine_stream(input, SteepField{0.25}, writer, settings);
        const TetsSummary s = writer.finish(input.chunk_count());
        return std::tuple{r, s, out};
    };
    const auto [whole, whole_summary, whole_path] = run("whole.tets", {}, 2);
    CHECK(whole.input_blocks == n);
    CHECK(whole_summary.tet_count > 4 * input.summary().tet_count);
    std::set<std::tuple<std::uint64_t, std::uint64_t, std::uint64_t>> expected, seen;
    const TetsReader whole_file(whole_path);
    for (const ChunkEntry& e : whole_file.index())
        expected.emplace(e.source_chunk, e.sequence, e.checksum);
    std::uint64_t digest = 0, tets = 0, block_count = 0;
    for (const auto& [name, range] : {std::pair{"c.tets", BlockRange{middle, n}}, std::pair{"a.tets", BlockRange{0, 1}},
                                      std::pair{"b.tets", BlockRange{1, middle}}}) {
        INFO(name);
        const auto [r, s, path] = run(name, range, 1);
        digest += s.digest;
        tets += r.input_tets;
        block_count += r.input_blocks;
        CHECK(r.input_blocks == range.end - range.first);
        TetsReader part(path);
        ChunkData piece;
        for (std::uint64_t k = 0; k < part.chunk_count(); ++k) {
            const ChunkEntry& e = part.index()[k];
            CHECK(seen.emplace(e.source_chunk, e.sequence, e.checksum).second);
            // A piece lies inside one block, the one its sequence names.
            const std::uint64_t block = blocks.first_of_chunk(e.source_chunk) + (e.sequence >> 32);
            CHECK(block >= range.first);
            CHECK(block < range.end);
            part.read_chunk(k, piece);
            for (const TetRecord& t : piece.tets)
                REQUIRE(t.origin / kWorkBlockTets == e.sequence >> 32);
        }
    }
    CHECK(seen == expected);
    CHECK(digest == whole_summary.digest);
    CHECK(tets == input.summary().tet_count);
    CHECK(block_count == n);
    // A block range past the file's blocks is refused before any work.
    CountingPieces sink;
    settings.blocks = {n + 1, n + 3};
    CHECK_THROWS_WITH(refine_stream(input, SteepField{0.25}, sink, settings),
                      Catch::Contains("work block range " + std::to_string(n + 1) + ":" + std::to_string(n + 3) +
                                      " is not within the file's " + std::to_string(n) + " blocks"));
    CHECK(sink.pieces == 0);
}

TEST_CASE("refine_stream: settings out of range are SettingErrors before any work, errors share one root",
          "[stream][refine_stream]") {
    const auto dir = test::work_dir("refine_stream_settings");
    const std::string box = tetstream::test::box_file(dir, 2, 0.1, 300);
    TetsReader input(box);
    CountingPieces sink;
    StreamSettings settings;
    settings.piece_bytes = 1000;
    CHECK_THROWS_AS(refine_stream(input, CrossesPlane{}, sink, settings), SettingError);
    settings.piece_bytes = 1 << 20;
    settings.chunks = {input.chunk_count() + 1, input.chunk_count() + 2};
    CHECK_THROWS_WITH(refine_stream(input, CrossesPlane{}, sink, settings), Catch::Contains("chunk range starts at"));
    settings.chunks = {};
    settings.traversal = Traversal::breadth_first;
    settings.breadth_first.max_elements = kMinBreadthFirstElements - 1;
    CHECK_THROWS_WITH(refine_stream(input, CrossesPlane{}, sink, settings), Catch::Contains("breadth-first elements"));
    settings.breadth_first.max_elements = kMaxBreadthFirstElements + 1;
    CHECK_THROWS_AS(refine_stream(input, CrossesPlane{}, sink, settings), SettingError);
    settings.chunks = {input.chunk_count() + 1, input.chunk_count() + 2};
    CHECK(sink.pieces == 0);
    // Every kind the library throws is a tetstream::Error.
    CHECK_THROWS_AS(refine_stream(input, CrossesPlane{}, sink, settings), Error);
    CHECK_THROWS_AS(TetsReader((dir / "missing.tets").string()), Error);
    RefineJobOptions o;
    o.input = box;
    o.split_rules = {"sufrace"};
    CHECK_THROWS_AS(prepare_refine_job(o), Error);
}

TEST_CASE("refine_job: one prepared job runs shards and reruns with the digest of a single run",
          "[stream][refine_job]") {
    const auto dir = test::work_dir("refine_stream_prepared");
    const std::string box = tetstream::test::box_file(dir, 4, 0.1, 300);
    auto grids = std::make_shared<GridSet>();
    grids->add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, 0.01, 3.0, "phi"));
    RefineJobOptions o;
    o.input = box;
    o.grids = grids;
    o.split_rules = {"surface@phi"};
    o.limits.min_length = 0.02;
    const PreparedRefineJob job = prepare_refine_job(o);
    CHECK(job.description().grid_rules);
    CHECK(job.description().attribute_names == std::vector<std::string>{"phi"});
    CHECK(job.header().attribute_count == 1);
    REQUIRE(job.field_criterion() != nullptr);
    const std::uint64_t chunks = TetsReader(box).chunk_count();
    const RefineJobResult whole = run_refine_job(job, (dir / "whole.tets").string(), {});
    const RefineJobResult again = run_refine_job(job, (dir / "again.tets").string(), {});
    const RefineJobResult low = run_refine_job(job, (dir / "low.tets").string(), {0, chunks / 2});
    const RefineJobResult high = run_refine_job(job, (dir / "high.tets").string(), {chunks / 2, chunks});
    CHECK(again.output.digest == whole.output.digest);
    CHECK(low.output.digest + high.output.digest == whole.output.digest);
    CHECK(low.counters.leaves + high.counters.leaves == whole.counters.leaves);
    CHECK(whole.prepare_seconds == job.prepare_seconds());
    // The prepared criterion streams through refine_stream itself too.
    TetsReader input(box);
    CountingPieces sink;
    StreamSettings settings;
    settings.limits = o.limits;
    settings.attribute_count = job.header().attribute_count;
    refine_stream(input, *job.field_criterion(), sink, settings);
    CHECK(sink.leaves == whole.counters.leaves);
}

}  // namespace tetstream
