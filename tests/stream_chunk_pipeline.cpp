// Tests of stream/chunk_pipeline.h (the chunks of a file through a
// parallel pipeline), stream/face_matching.h (the in-chunk matching it runs)
// and of the passes built on them: verify and export give the same answer,
// to the bit, on any number of threads.
#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <stdexcept>

#include "stream_check.h"
#include "tetstream/stream/chunk_pipeline.h"
#include "tetstream/stream/face_matching.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/refine_job.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

struct Seen {
    std::uint64_t tets = 0;
    std::uint64_t checksum = 0;
};

bool same_chunk(const ChunkData& a, const ChunkData& b) {
    if (a.source_chunk != b.source_chunk || a.sequence != b.sequence || a.tets.size() != b.tets.size() ||
        a.vertices.size() != b.vertices.size())
        return false;
    for (std::size_t t = 0; t < a.tets.size(); ++t)
        if (a.tets[t].v != b.tets[t].v || a.tets[t].origin != b.tets[t].origin) return false;
    for (std::size_t i = 0; i < a.vertices.size(); ++i)
        if (a.vertices[i].key != b.vertices[i].key || a.vertices[i].position != b.vertices[i].position) return false;
    return true;
}

/// The open faces and pairs of a chunk by an ordered map of sorted corner
/// triples: the oracle of match_chunk_faces.
struct FaceCount {
    std::uint64_t open = 0, interior = 0, bad = 0;
};
FaceCount count_faces(const ChunkData& c) {
    std::map<std::array<std::uint32_t, 3>, std::vector<bool>> uses;
    for (const TetRecord& t : c.tets)
        for (int f = 0; f < 4; ++f) {
            std::array<std::uint32_t, 3> v{t.v[kTetFaceCorners[f][0]], t.v[kTetFaceCorners[f][1]],
                                           t.v[kTetFaceCorners[f][2]]};
            const bool odd = detail::sort3(v, std::less<>());
            uses[v].push_back(odd);
        }
    FaceCount n;
    for (const auto& [face, odd] : uses) {
        if (odd.size() == 1) ++n.open;
        else if (odd.size() == 2 && odd[0] != odd[1]) ++n.interior;
        else ++n.bad;
    }
    return n;
}

FaceCount match(const ChunkData& c, FaceMatchScratch& scratch, std::vector<std::string>* errors = nullptr) {
    FaceCount n;
    match_chunk_faces(
        c, scratch, [&](std::uint32_t, std::uint8_t, bool) { ++n.open; },
        [&](const std::string& e) {
            ++n.bad;
            if (errors) errors->push_back(e);
        },
        n.interior);
    return n;
}

}  // namespace

TEST_CASE("chunk_pipeline: every chunk once, decoded as read_chunk decodes it, collected in order",
          "[stream][chunk_pipeline]") {
    const auto dir = test::work_dir("chunk_pipeline_order");
    const test::RefinedBox files = test::refined_box(dir, 0.03);
    TetsReader reader(files.leaves);
    REQUIRE(reader.chunk_count() > 8);
    std::vector<ChunkData> expected(reader.chunk_count());
    for (std::uint64_t k = 0; k < reader.chunk_count(); ++k)
        reader.read_chunk(k, expected[k]);
    for (unsigned threads : {1u, 2u, 8u}) {
        for (auto [first, end] : {std::pair<std::uint64_t, std::uint64_t>{0, reader.chunk_count()},
                                  std::pair<std::uint64_t, std::uint64_t>{3, reader.chunk_count() - 2}}) {
            INFO(threads << " threads, chunks " << first << ":" << end);
            std::vector<std::uint64_t> collected;
            std::atomic<std::uint64_t> worked{0}, mismatched{0};
            struct Slot {
                std::uint64_t chunk = ~std::uint64_t(0);
                std::uint64_t tets = 0;
            };
            for_each_chunk<Slot>(
                reader, first, end, ChunkPipelineSettings{threads, 2},
                [&](std::uint64_t k, const ChunkData& c, Slot& slot) {
                    ++worked;
                    if (!same_chunk(c, expected[k])) ++mismatched;
                    slot.chunk = k;
                    slot.tets = c.tets.size();
                },
                [&](std::uint64_t k, const ChunkData& c, const Slot& slot) {
                    // The slot is the one work filled for this very chunk.
                    if (slot.chunk != k || slot.tets != c.tets.size()) ++mismatched;
                    collected.push_back(k);
                });
            CHECK(worked == end - first);
            CHECK(mismatched == 0);
            std::vector<std::uint64_t> in_order(end - first);
            for (std::uint64_t k = first; k < end; ++k)
                in_order[k - first] = k;
            CHECK(collected == in_order);
        }
    }
}

TEST_CASE("chunk_pipeline: an error in any stage stops it and reaches the caller, a corrupt chunk names its file",
          "[stream][chunk_pipeline]") {
    const auto dir = test::work_dir("chunk_pipeline_errors");
    const test::RefinedBox files = test::refined_box(dir, 0.03);
    struct Slot {};
    for (unsigned threads : {1u, 2u}) {
        TetsReader reader(files.leaves);
        std::atomic<std::uint64_t> collected{0};
        CHECK_THROWS_WITH(for_each_chunk<Slot>(
                              reader, 0, reader.chunk_count(), ChunkPipelineSettings{threads, 2},
                              [&](std::uint64_t k, const ChunkData&, Slot&) {
                                  if (k == 5) throw FormatError("chunk five is bad");
                              },
                              [&](std::uint64_t, const ChunkData&, const Slot&) { ++collected; }),
                          "chunk five is bad");
        CHECK(collected <= 5);
        CHECK_THROWS_AS(for_each_chunk<Slot>(
                            reader, 0, reader.chunk_count(), ChunkPipelineSettings{threads, 2},
                            [&](std::uint64_t, const ChunkData&, Slot&) {},
                            [&](std::uint64_t k, const ChunkData&, const Slot&) {
                                if (k == 2) throw std::runtime_error("collect failed");
                            }),
                        std::runtime_error);
    }
    // One payload byte of chunk 4 flipped: the checksum, checked in the
    // parallel stage, fails with the file and the chunk named.
    const std::string damaged = (dir / "damaged.tets").string();
    fs::copy_file(files.leaves, damaged);
    std::uint64_t offset = 0;
    {
        TetsReader reader(damaged);
        offset = reader.index()[4].offset + kChunkHeaderBytes + 3;
    }
    {
        std::fstream f(damaged, std::ios::in | std::ios::out | std::ios::binary);
        f.seekg(static_cast<std::streamoff>(offset));
        const char byte = static_cast<char>(f.get() ^ 0x5A);
        f.seekp(static_cast<std::streamoff>(offset));
        f.put(byte);
    }
    TetsReader reader(damaged);
    CHECK_THROWS_WITH(for_each_chunk<Slot>(
                          reader, 0, reader.chunk_count(), ChunkPipelineSettings{2, 2},
                          [](std::uint64_t, const ChunkData&, Slot&) {}, [](std::uint64_t, const ChunkData&, const Slot&) {}),
                      Catch::Contains(damaged) && Catch::Contains("chunk 4") && Catch::Contains("checksum"));
    const auto cli = test::run(test::cli() + " verify " + damaged + " --quiet");
    CHECK(cli.status != 0);
    CHECK_THAT(cli.output, Catch::Contains(damaged) && Catch::Contains("chunk 4"));
}

TEST_CASE("face_matching: a tetrahedron sorted once gives each face sorted, with the parity of sorting it alone",
          "[stream][face_matching]") {
    std::array<std::uint32_t, 4> v{3, 17, 40, 1000};
    int orders = 0;
    do {
        const detail::SortedCorners s = detail::sort_corners(v);
        for (int i = 0; i < 4; ++i) {
            const int f = static_cast<int>(s.corner(i));
            std::array<std::uint32_t, 3> face{v[kTetFaceCorners[f][0]], v[kTetFaceCorners[f][1]],
                                              v[kTetFaceCorners[f][2]]};
            const bool odd = detail::sort3(face, std::less<>());
            CHECK(s.face(i) == face);
            CHECK(s.face_odd(i) == std::uint32_t(odd));
        }
        ++orders;
    } while (std::next_permutation(v.begin(), v.end()));
    CHECK(orders == 24);
}

TEST_CASE("face_matching: the buckets find exactly the faces and pairs an ordered map finds",
          "[stream][face_matching]") {
    const auto dir = test::work_dir("face_matching_oracle");
    const test::RefinedBox files = test::refined_box(dir, 0.05);
    TetsReader reader(files.leaves);
    FaceMatchScratch scratch;  // reused over chunks of every size, shuffled and damaged
    std::mt19937 rng(11);
    for (std::uint64_t k = 0; k < reader.chunk_count(); ++k) {
        ChunkData c;
        reader.read_chunk(k, c);
        INFO("chunk " << k << ", " << c.tets.size() << " leaves");
        const FaceCount want = count_faces(c);
        const FaceCount got = match(c, scratch);
        CHECK(got.open == want.open);
        CHECK(got.interior == want.interior);
        CHECK(got.bad == 0);
        CHECK(2 * want.interior + want.open == 4 * c.tets.size());
        // The order of leaves changes the order of faces, never the answer.
        std::shuffle(c.tets.begin(), c.tets.end(), rng);
        const FaceCount shuffled = match(c, scratch);
        CHECK(shuffled.open == want.open);
        CHECK(shuffled.interior == want.interior);
    }
    ChunkData c;
    reader.read_chunk(0, c);
    REQUIRE(c.tets.size() > 4);
    const FaceCount want = count_faces(c);
    // A leaf stored twice: each of its faces is now held on the same side twice.
    ChunkData twice = c;
    twice.tets.push_back(c.tets[2]);
    std::vector<std::string> errors;
    const FaceCount dup = match(twice, scratch, &errors);
    CHECK(dup.bad == 4);
    CHECK(std::any_of(errors.begin(), errors.end(),
                      [](const std::string& e) { return e.find("on the same side") != std::string::npos; }));
    // A third leaf on an interior face: non-manifold, and counted once.
    ChunkData third = c;
    TetRecord extra = c.tets[0];
    std::swap(extra.v[0], extra.v[1]);  // the other side of face 2 and 3's corners 0 and 1
    third.tets.push_back(extra);
    errors.clear();
    const FaceCount non_manifold = match(third, scratch, &errors);
    CHECK(non_manifold.bad >= 1);
    CHECK(non_manifold.bad == count_faces(third).bad);
    // Back to the sound chunk: nothing of the damaged ones stays in the scratch.
    const FaceCount again = match(c, scratch);
    CHECK(again.open == want.open);
    CHECK(again.interior == want.interior);
    CHECK(again.bad == 0);
}

TEST_CASE("chunk_pipeline: verify checks a large chunk in three tasks and reports in one thread's order",
          "[stream][chunk_pipeline]") {
    // Chunks of refine's output past a few thousand leaves have their key,
    // leaf and face checks run as three tasks; each keeps its own errors and
    // the chunk's are reported keys first, then leaves, then faces.
    const auto dir = test::work_dir("chunk_pipeline_large_chunk");
    const test::RefinedBox files = test::refined_box(dir, 0.015);
    const std::string damaged = (dir / "damaged.tets").string();
    std::uint64_t large = ~std::uint64_t(0);
    test::rewrite_chunks(files.leaves, damaged, [&](std::uint64_t k, ChunkData& c) {
        if (large == ~std::uint64_t(0) && c.tets.size() > 20000) {
            large = k;
            c.vertices[1].key = c.vertices[0].key;               // a key twice
            std::swap(c.tets[5].v[0], c.tets[5].v[1]);            // inverted, faces on the wrong side
        }
    });
    REQUIRE(large != ~std::uint64_t(0));
    VerifyOptions v;
    v.input = damaged;
    v.max_reported = 1000;
    v.threads = 1;
    const VerifyReport one = verify_mesh(v);
    REQUIRE_FALSE(one.ok);
    const std::string chunk = damaged + ": chunk " + std::to_string(large);
    const auto first_of = [&](const std::string& text) {
        return std::find_if(one.errors.begin(), one.errors.end(),
                            [&](const std::string& e) { return e.find(text) != std::string::npos; }) -
               one.errors.begin();
    };
    const auto keys = first_of(chunk + " stores one vertex key twice");
    const auto leaf = first_of(chunk + ", leaf 5 is inverted");
    const auto faces = first_of(chunk + ": leaves ");
    for (const std::string& e : one.errors)
        UNSCOPED_INFO(e);
    REQUIRE(faces < static_cast<std::ptrdiff_t>(one.errors.size()));
    CHECK(keys < leaf);
    CHECK(leaf < faces);
    CHECK(one.inverted == 1);
    for (unsigned threads : {2u, 4u}) {
        INFO(threads << " threads");
        v.threads = threads;
        test::check_same_report(verify_mesh(v), one);
    }
}

TEST_CASE("chunk_pipeline: verify and export give the same report and the same bytes on any thread count",
          "[stream][chunk_pipeline]") {
    const auto dir = test::work_dir("chunk_pipeline_threads");
    const test::RefinedBox files = test::refined_box(dir, 0.03);
    VerifyOptions v;
    v.input = files.leaves;
    v.reference = files.box;
    v.threads = 1;
    const VerifyReport one = verify_mesh(v);
    REQUIRE(one.ok);
    CHECK(one.threads == 1);
    for (unsigned threads : {2u, 3u, 0u}) {
        INFO(threads << " threads");
        v.threads = threads;
        test::check_same_report(verify_mesh(v), one);
    }
    // A damaged file: the same errors, in the same order, on any thread count.
    const std::string damaged = (dir / "damaged.tets").string();
    test::rewrite_chunks(files.leaves, damaged, [&](std::uint64_t k, ChunkData& c) {
        if (k % 3 == 1) std::swap(c.tets[1].v[0], c.tets[1].v[1]);  // inverted, faces on the wrong side
        if (k % 5 == 2) c.tets.pop_back();                            // a hole
    });
    v.input = damaged;
    v.threads = 1;
    const VerifyReport bad_one = verify_mesh(v);
    CHECK_FALSE(bad_one.ok);
    CHECK(bad_one.errors_total > bad_one.errors.size());
    for (unsigned threads : {2u, 4u}) {
        INFO(threads << " threads, damaged");
        v.threads = threads;
        test::check_same_report(verify_mesh(v), bad_one);
    }
    // Export: the same bytes, a single file and a .pvtu's pieces (each
    // thread count in its own directory, so the index names the same pieces).
    for (const std::string ext : {".vtu", ".pvtu", ".msh"}) {
        std::string first;
        for (unsigned threads : {1u, 2u, 4u}) {
            INFO(ext << ", " << threads << " threads");
            const fs::path out = dir / ("threads" + std::to_string(threads));
            fs::create_directories(out);
            ExportOptions e;
            e.input = files.leaves;
            e.output = (out / ("mesh" + ext)).string();
            e.threads = threads;
            e.chunks_per_piece = 3;
            const ExportReport r = export_mesh(e);
            std::string bytes = test::file_bytes(e.output);
            if (ext == ".pvtu") {
                CHECK(r.pieces > 3);
                for (std::uint64_t p = 0; p < r.pieces; ++p) {
                    char name[32];
                    std::snprintf(name, sizeof name, "mesh_%05llu.vtu", static_cast<unsigned long long>(p));
                    bytes += test::file_bytes((out / name).string());
                }
            }
            if (first.empty())
                first = bytes;
            else
                CHECK(bytes == first);
        }
    }
}
