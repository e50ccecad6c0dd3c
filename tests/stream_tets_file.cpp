// Tests of stream/tets_file.h: the chunked file, its validation and errors.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include <cmath>
#include <cstring>
#include <random>
#include <set>

#include "chunk_payload.h"
#include "stream_check.h"
#include "tetstream/core/refine.h"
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

// ---------------------------------------------------------------------------
// Version 2.0 payloads (stream/src/chunk_payload.h) and version 1.0 files.

namespace {

/// A chunk that exercises every field: scattered indices, origins that
/// repeat, step, jump back and forth, every face code, attributes with
/// signed zeros and subnormals, levels up to the ceiling.
ChunkData random_chunk(std::uint64_t seed, std::uint32_t vertices, std::uint32_t tets) {
    std::mt19937_64 rng(seed);
    ChunkData c;
    c.source_chunk = seed;
    c.sequence = 1;
    std::uniform_real_distribution<double> coordinate(-3.0, 3.0);
    for (std::uint32_t i = 0; i < vertices; ++i) {
        Vertex v = make_input_vertex({coordinate(rng), coordinate(rng), coordinate(rng)}, rng());
        v.key.hi = rng();
        v.level = static_cast<std::uint32_t>(rng() % (kLevelCeiling + 1));
        const double odd[] = {-0.0, 0.0, 4.9e-324, -1e300, 0.1};
        for (int a = 0; a < kMaxVertexAttributes; ++a)
            v.attributes[a] = rng() % 3 ? coordinate(rng) : odd[rng() % 5];
        c.vertices.push_back(v);
    }
    std::uint32_t origin = 0;
    for (std::uint32_t i = 0; i < tets; ++i) {
        TetRecord t;
        for (auto& index : t.v)
            index = rng() % 4 ? static_cast<std::uint32_t>(rng() % vertices)
                              : (i ? c.tets.back().v[rng() % 4] : 0u);
        const unsigned step = static_cast<unsigned>(rng() % 5);
        origin = step == 0 ? origin : step == 1 ? origin + 1 : step == 2 ? origin + 1000 : step == 3 && origin > 7 ? origin - 7 : 0xFFFFFFF0u + (origin & 7);
        t.origin = origin;
        t.faces = 0;
        for (int f = 0; f < 4; ++f)
            t.faces |= static_cast<std::uint16_t>((rng() % 2 ? kInteriorFace : rng() % 4) << (4 * f));
        c.tets.push_back(t);
    }
    return c;
}

void require_same_content(const ChunkData& a, const ChunkData& b, std::uint32_t attributes) {
    REQUIRE(a.vertices.size() == b.vertices.size());
    REQUIRE(a.tets.size() == b.tets.size());
    for (std::size_t i = 0; i < a.vertices.size(); ++i) {
        REQUIRE(std::memcmp(a.vertices[i].position.data(), b.vertices[i].position.data(), 24) == 0);
        REQUIRE(a.vertices[i].key == b.vertices[i].key);
        REQUIRE(a.vertices[i].level == b.vertices[i].level);
        REQUIRE(std::memcmp(a.vertices[i].attributes.data(), b.vertices[i].attributes.data(), 8 * attributes) == 0);
    }
    for (std::size_t i = 0; i < a.tets.size(); ++i) {
        REQUIRE(a.tets[i].v == b.tets[i].v);
        REQUIRE(a.tets[i].origin == b.tets[i].origin);
        REQUIRE(a.tets[i].faces == b.tets[i].faces);
    }
}

std::vector<unsigned char> encode(std::uint32_t major, std::uint32_t attributes, const ChunkData& c) {
    std::vector<unsigned char> out(
        detail::payload_most_bytes(major, attributes, c.vertices.size(), c.tets.size()));
    out.resize(detail::encode_payload(major, attributes, c, out.data()));
    return out;
}

ChunkData decode(std::uint32_t major, std::uint32_t attributes, const std::vector<unsigned char>& payload,
                 std::size_t vertices, std::size_t tets) {
    ChunkData c;
    c.vertices.resize(vertices);
    c.tets.resize(tets);
    detail::decode_payload(major, attributes, payload.data(), payload.size(), c);
    return c;
}

}  // namespace

TEST_CASE("tets_file: version 2 payloads hold every field bit for bit, in their byte bounds", "[stream][tets_file]") {
    for (std::uint32_t attributes = 0; attributes <= kMaxVertexAttributes; ++attributes)
        for (std::uint64_t seed = 1; seed <= 20; ++seed) {
            INFO("attributes " << attributes << " seed " << seed);
            const ChunkData c = random_chunk(seed, 1 + static_cast<std::uint32_t>(seed * 37 % 300), 500);
            for (std::uint32_t major : {1u, 2u}) {
                const auto payload = encode(major, attributes, c);
                CHECK(payload.size() >= detail::payload_least_bytes(major, attributes, c.vertices.size(), 500));
                CHECK(payload.size() <= detail::payload_most_bytes(major, attributes, c.vertices.size(), 500));
                require_same_content(decode(major, attributes, payload, c.vertices.size(), 500), c, attributes);
            }
        }
}

TEST_CASE("tets_file: version 3 origin tables with 0 to 8 cell values round-trip within their byte bounds",
          "[stream][tets_file][tags]") {
    for (std::uint32_t cells = 0; cells <= std::uint32_t(kMaxCellValues); ++cells)
        for (std::uint64_t seed = 1; seed <= 5; ++seed) {
            INFO("cells " << cells << " seed " << seed);
            ChunkData c = random_chunk(seed, 200, 300);
            std::set<std::uint32_t> origins;
            for (const TetRecord& t : c.tets)
                origins.insert(t.origin);
            for (const std::uint32_t o : origins) {  // the largest fields there are
                OriginTags e;
                e.origin = o;
                e.region = 0x7FFFFFFF;
                e.element = ~std::uint64_t(0) - o;
                e.faces = {0x7FFFFFFF, 1, 0, 0x7FFFFFFF};
                e.twins = 9;
                for (std::uint32_t v = 0; v < cells; ++v)
                    e.cells[v] = double(o) / 3 - double(v) * 1e300;
                c.origins.push_back(e);
            }
            std::vector<unsigned char> payload(detail::payload_most_bytes(3, 1, c.vertices.size(), 300, cells));
            payload.resize(detail::encode_payload(3, 1, c, payload.data(), cells));
            CHECK(payload.size() >= detail::payload_least_bytes(3, 1, c.vertices.size(), 300, cells));
            ChunkData back;
            back.vertices.resize(c.vertices.size());
            back.tets.resize(300);
            detail::decode_payload(3, 1, payload.data(), payload.size(), back, cells);
            CHECK(back.origins == c.origins);
            // Read with one value fewer or more, the payload does not add up.
            if (cells > 0)
                CHECK_THROWS_AS(detail::decode_payload(3, 1, payload.data(), payload.size(), back, cells - 1),
                                detail::PayloadError);
        }
}

TEST_CASE("tets_file: a version 2 payload that lies is refused with its offset, never read past its end",
          "[stream][tets_file]") {
    const std::uint32_t A = 1;
    ChunkData c = random_chunk(3, 40, 60);
    c.vertices[0].level = 5;
    const auto good = encode(2, A, c);
    const std::size_t fixed = 40 * (40 + 8 * A);
    auto refuses = [&](const std::vector<unsigned char>& payload, const std::string& what) {
        try {
            decode(2, A, payload, 40, 60);
            FAIL("accepted: " << what);
        } catch (const detail::PayloadError& e) {
            CHECK(e.offset <= payload.size());
            CHECK_THAT(e.what, Catch::Contains(what));
        }
    };
    // Cut anywhere after the fixed fields: a record runs past the end.
    for (std::size_t n = fixed; n < good.size(); ++n)
        refuses(std::vector<unsigned char>(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n)), "ends inside");
    auto extra = good;
    extra.push_back(0);
    refuses(extra, "1 bytes are left");
    // An overlong varint in the first level, a level past the ceiling.
    auto overlong = good;
    overlong.insert(overlong.begin() + static_cast<std::ptrdiff_t>(fixed), {0x80, 0x80, 0x80, 0x80, 0x80});
    refuses(overlong, "longer than 5 bytes");
    auto high = good;
    high.erase(high.begin() + static_cast<std::ptrdiff_t>(fixed));  // the first level (one byte: < 128 below)
    high.insert(high.begin() + static_cast<std::ptrdiff_t>(fixed), {0xFF, 0xFF, 0x03});
    REQUIRE(c.vertices[0].level < 128);
    refuses(high, "has level");
    // A non-finite coordinate.
    auto nan = good;
    const double not_a_number = std::nan("");
    std::memcpy(nan.data() + 8, &not_a_number, 8);
    refuses(nan, "non-finite coordinate");
    // The first record: unknown flags, then an index past the vertices.
    std::size_t first = fixed;
    for (const Vertex& v : c.vertices)
        first += v.level < 128 ? 1 : v.level < 16384 ? 2 : 3;
    auto flags = good;
    flags[first] = 0x7F;
    refuses(flags, "unknown flags");
    ChunkData past = c;
    past.tets[0] = {{0, 1, 2, 3}, 0, 0xFFFF};  // flags: same origin (0), no face on the origin's
    auto index = encode(2, A, past);
    REQUIRE(index[first] == 0x10);
    REQUIRE(index[first + 1] == 0);  // the first index, zigzag(0 - 0)
    index[first + 1] = 0x7E;         // zigzag 126: vertex 63
    refuses(index, "refers to vertex 63 of 40");
}

TEST_CASE("tets_file: version 1.0 files are still read, and hold the leaves version 2.0 holds", "[stream][tets_file]") {
    const auto dir = test::work_dir("tets_file_versions");
    TetsHeader h;
    h.kind = TetsKind::leaves;
    h.attribute_count = 2;
    h.attribute_names = {"phi", "psi", "", ""};
    std::vector<ChunkData> chunks;
    for (std::uint64_t k = 0; k < 3; ++k) {
        chunks.push_back(random_chunk(k + 10, 200, 300));
        chunks.back().source_chunk = k;
    }
    std::uint64_t bytes[3] = {};
    for (std::uint32_t major : {1u, 2u}) {
        h.version_major = major;
        const std::string path = (dir / ("v" + std::to_string(major) + ".tets")).string();
        TetsWriter w(path, h);
        for (const ChunkData& c : chunks)
            w.append_chunk(c);
        const TetsSummary s = w.finish(3);
        bytes[major] = fs::file_size(path);
        TetsReader r(path);
        CHECK(r.header().version_major == major);
        CHECK(r.summary().volume == s.volume);
        ChunkData back;
        for (std::uint64_t k = 0; k < 3; ++k) {
            r.read_chunk(k, back);
            require_same_content(back, chunks[k], 2);
        }
        CHECK_THAT(describe(path, true), Catch::Contains("format " + std::to_string(major) + ".0, complete"));
    }
    // The random chunks' indices and origins jump more than leaves' do.
    CHECK(bytes[2] < bytes[1]);
    h.version_major = 3;
    CHECK_THROWS_AS(TetsWriter((dir / "v3.tets").string(), h), SettingError);
}
