// Tests of stream/tets_file.h: the chunked file, its validation and errors.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "stream_check.h"
#include "tetstream/stream/tets_file.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

ChunkData small_chunk(std::uint64_t source, std::uint64_t sequence, double shift) {
    ChunkData c;
    c.source_chunk = source;
    c.sequence = sequence;
    c.vertices = {
        make_input_vertex({0 + shift, 0, 0}, 4 * source), make_input_vertex({1 + shift, 0, 0}, 4 * source + 1),
        make_input_vertex({0 + shift, 1, 0}, 4 * source + 2), make_input_vertex({0 + shift, 0, 1}, 4 * source + 3)};
    c.vertices[2].level = 3;
    c.vertices[1].attributes[0] = -0.25;
    c.tets = {{{0, 1, 2, 3}, 0, kOwnFaces}};
    return c;
}

std::string write_two_chunks(const fs::path& dir) {
    const std::string path = (dir / "two.tets").string();
    TetsHeader h;
    h.kind = TetsKind::leaves;
    h.attribute_count = 1;
    h.attribute_names[0] = "phi";
    h.generator = "test";
    TetsWriter w(path, h);
    // Written out of canonical order: the index puts them back.
    w.append_chunk(small_chunk(1, 0, 5.0));
    w.append_chunk(small_chunk(0, 1, 2.0));
    w.append_chunk(small_chunk(0, 0, 0.0));
    w.finish(2);
    return path;
}

void flip_byte(const std::string& path, std::uint64_t offset) {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(static_cast<std::streamoff>(offset));
    char c;
    f.read(&c, 1);
    c = static_cast<char>(c ^ 0x10);
    f.seekp(static_cast<std::streamoff>(offset));
    f.write(&c, 1);
}

}  // namespace

TEST_CASE("tets_file: round trip in canonical order", "[stream][tets_file]") {
    const auto dir = test::work_dir("tets_file_round_trip");
    const std::string path = write_two_chunks(dir);
    REQUIRE(fs::exists(path));
    REQUIRE_FALSE(fs::exists(path + ".partial"));
    TetsReader r(path);
    CHECK(r.header().kind == TetsKind::leaves);
    CHECK(r.header().attribute_names[0] == "phi");
    CHECK(r.header().generator == "test");
    REQUIRE(r.chunk_count() == 3);
    CHECK(r.summary().tet_count == 3);
    CHECK(r.summary().source_chunk_count == 2);
    CHECK(r.summary().volume == Approx(3.0 / 6.0));
    CHECK(r.summary().bbox_max[0] == 6.0);
    const std::array<std::pair<std::uint64_t, std::uint64_t>, 3> order{{{0, 0}, {0, 1}, {1, 0}}};
    ChunkData c;
    for (std::uint64_t k = 0; k < 3; ++k) {
        r.read_chunk(k, c);
        CHECK(c.source_chunk == order[k].first);
        CHECK(c.sequence == order[k].second);
        const ChunkData want = small_chunk(order[k].first, order[k].second, k == 0 ? 0.0 : k == 1 ? 2.0 : 5.0);
        REQUIRE(c.vertices.size() == 4);
        for (int i = 0; i < 4; ++i) {
            CHECK(c.vertices[i].position == want.vertices[i].position);
            CHECK(c.vertices[i].key == want.vertices[i].key);
            CHECK(c.vertices[i].level == want.vertices[i].level);
            CHECK(c.vertices[i].attributes[0] == want.vertices[i].attributes[0]);
        }
        CHECK(c.tets[0].v == want.tets[0].v);
        CHECK(c.tets[0].faces == kOwnFaces);
    }
}

TEST_CASE("tets_file: the digest is a sum over chunks", "[stream][tets_file]") {
    const auto dir = test::work_dir("tets_file_digest");
    TetsHeader h;
    auto write = [&](const std::string& name, std::vector<int> sources) {
        TetsWriter w((dir / name).string(), h);
        for (int s : sources)
            w.append_chunk(small_chunk(static_cast<std::uint64_t>(s), 0, s));
        return w.finish().digest;
    };
    const std::uint64_t all = write("all.tets", {0, 1, 2, 3});
    const std::uint64_t reversed = write("reversed.tets", {3, 2, 1, 0});
    const std::uint64_t low = write("low.tets", {0, 1});
    const std::uint64_t high = write("high.tets", {2, 3});
    CHECK(all == reversed);
    CHECK(all == low + high);
    CHECK(all != low);
}

TEST_CASE("tets_file: damage is a clear error naming file, place and problem", "[stream][tets_file]") {
    const auto dir = test::work_dir("tets_file_damage");
    const std::string good = write_two_chunks(dir);
    const auto size = fs::file_size(good);

    SECTION("a flipped byte in a chunk payload fails its checksum") {
        const std::string bad = (dir / "flipped.tets").string();
        fs::copy_file(good, bad);
        flip_byte(bad, kFileHeaderBytes + kChunkHeaderBytes + 3);
        TetsReader r(bad);  // header, index and trailer are intact
        ChunkData c;
        bool failed = false;
        for (std::uint64_t k = 0; k < r.chunk_count(); ++k) {
            try {
                r.read_chunk(k, c);
            } catch (const FormatError& e) {
                failed = true;
                CHECK_THAT(e.what(), Catch::Contains(bad) && Catch::Contains("chunk") && Catch::Contains("checksum"));
            }
        }
        CHECK(failed);
    }
    SECTION("a truncated file is incomplete") {
        const std::string bad = (dir / "truncated.tets").string();
        fs::copy_file(good, bad);
        fs::resize_file(bad, size - 7);
        CHECK_THROWS_WITH(TetsReader(bad), Catch::Contains(bad) && Catch::Contains("incomplete"));
    }
    SECTION("a file cut inside the header") {
        const std::string bad = (dir / "short.tets").string();
        fs::copy_file(good, bad);
        fs::resize_file(bad, 100);
        CHECK_THROWS_WITH(TetsReader(bad), Catch::Contains("header") && Catch::Contains("byte 0"));
    }
    SECTION("not a .tets file") {
        const std::string bad = (dir / "text.tets").string();
        std::ofstream(bad) << std::string(2000, 'x');
        CHECK_THROWS_WITH(TetsReader(bad), Catch::Contains("magic"));
    }
    SECTION("a damaged index") {
        const std::string bad = (dir / "index.tets").string();
        fs::copy_file(good, bad);
        flip_byte(bad, size - kTrailerBytes - 10);
        CHECK_THROWS_WITH(TetsReader(bad), Catch::Contains("index checksum"));
    }
    SECTION("a damaged trailer") {
        const std::string bad = (dir / "trailer.tets").string();
        fs::copy_file(good, bad);
        flip_byte(bad, size - kTrailerBytes + 20);
        CHECK_THROWS_WITH(TetsReader(bad), Catch::Contains("trailer checksum"));
    }
}

TEST_CASE("tets_file: a file the reader refuses is closed again, however many are tried", "[stream][tets_file]") {
    // A library reads many files in one process (a fuzz campaign found the
    // reader's refusal leaked its descriptor, 1024 refusals ended it).
    const auto dir = test::work_dir("tets_file_refusals");
    const std::string good = write_two_chunks(dir), bad = (dir / "bad.tets").string();
    fs::copy_file(good, bad);
    flip_byte(bad, fs::file_size(bad) - kTrailerBytes + 20);
    auto open_descriptors = [] {
        return std::distance(fs::directory_iterator("/proc/self/fd"), fs::directory_iterator{});
    };
    const auto before = open_descriptors();
    for (int i = 0; i < 3000; ++i)
        REQUIRE_THROWS_AS(TetsReader(bad), FormatError);
    CHECK(open_descriptors() == before);
    CHECK(TetsReader(good).chunk_count() > 0);
}

TEST_CASE("tets_file: an unfinished writer leaves nothing under the final name", "[stream][tets_file]") {
    const auto dir = test::work_dir("tets_file_unfinished");
    const std::string path = (dir / "never.tets").string();
    {
        TetsWriter w(path, TetsHeader{});
        w.append_chunk(small_chunk(0, 0, 0));
        CHECK(std::distance(fs::directory_iterator(dir), fs::directory_iterator()) == 1);  // its temporary
        CHECK_FALSE(fs::exists(path));
    }
    CHECK(fs::is_empty(dir));
}

TEST_CASE("tets_file: the writer refuses bad chunks", "[stream][tets_file]") {
    const auto dir = test::work_dir("tets_file_refuse");
    TetsWriter w((dir / "x.tets").string(), TetsHeader{});
    ChunkData c = small_chunk(0, 0, 0);
    c.tets[0].v[2] = 9;
    CHECK_THROWS_AS(w.append_chunk(c), SettingError);
    w.append_chunk(small_chunk(0, 0, 0));
    w.append_chunk(small_chunk(0, 0, 0));  // the same (source, sequence) twice
    CHECK_THROWS_AS(w.finish(), std::logic_error);
}

TEST_CASE("tets_file: info says what it checked, --check reads every chunk, a damaged header is damage",
          "[stream][tets_file][reliability]") {
    const auto dir = test::work_dir("tets_file_info");
    const std::string path = (dir / "two.tets").string();
    {
        TetsWriter w(path, TetsHeader{});
        w.append_chunk(small_chunk(0, 0, 0));
        w.append_chunk(small_chunk(1, 0, 1));
        w.finish();
    }
    CHECK_THAT(describe(path), Catch::Contains("the chunks were not read"));
    CHECK_THAT(describe(path, true), Catch::Contains("every chunk read and its checksum valid"));
    auto damaged = [&](const std::string& name, std::uint64_t at) {
        std::string bytes;
        {
            std::ifstream in(path, std::ios::binary);
            bytes.assign(std::istreambuf_iterator<char>(in), {});
        }
        bytes[at] = static_cast<char>(bytes[at] ^ 0x5A);
        const std::string out = (dir / name).string();
        std::ofstream(out, std::ios::binary) << bytes;
        return out;
    };
    // A payload byte of the second chunk: the index is intact.
    const TetsReader r(path);
    const std::string chunk = damaged("chunk.tets", r.index()[1].offset + kChunkHeaderBytes + 3);
    CHECK_THAT(describe(chunk), Catch::Contains("the chunks were not read"));
    CHECK_THROWS_WITH(describe(chunk, true), Catch::Contains("chunk 1") && Catch::Contains("checksum mismatch"));
    // The version field: the header checksum speaks first.
    const std::string header = damaged("header.tets", 9);
    CHECK_THROWS_WITH(TetsReader(header), Catch::Contains("header checksum mismatch") && !Catch::Contains("version"));
}
