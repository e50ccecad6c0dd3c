// tetstream — the payload of a .tets chunk; see chunk_payload.h.
#include "chunk_payload.h"
#include "little_endian.h"

#include <cmath>
#include <cstring>

#include "tetstream/core/geometry.h"
#include "tetstream/core/refine.h"

namespace tetstream::detail {
namespace {


constexpr std::uint64_t kMostLevelBytes = 3;  // kLevelCeiling < 2^21
constexpr std::uint64_t kMostTetBytes = 1 + 1 + 5 + 4 * 5;
constexpr std::uint64_t kLeastTetBytes = 1 + 4;
static_assert(kLevelCeiling < (1u << 21));

constexpr std::uint32_t kFaceBits = 0x0F, kSameOrigin = 0x10, kNextOrigin = 0x20;
// Version 3's origin table: a count, then per entry an origin step, region,
// element (64-bit varint), a byte of tagged faces (low 4 bits) and twins
// (high 4), and a tag per tagged face.
constexpr std::uint64_t kMostOriginBytes = 5 + 5 + 10 + 1 + 4 * 5;
constexpr std::uint64_t kLeastOriginBytes = 1 + 1 + 1 + 1;

unsigned char* put_varint64(unsigned char* p, std::uint64_t v) {
    while (v >= 0x80) {
        *p++ = static_cast<unsigned char>(v | 0x80);
        v >>= 7;
    }
    *p++ = static_cast<unsigned char>(v);
    return p;
}
unsigned char* put_varint(unsigned char* p, std::uint32_t v) {
    while (v >= 0x80) {
        *p++ = static_cast<unsigned char>(v | 0x80);
        v >>= 7;
    }
    *p++ = static_cast<unsigned char>(v);
    return p;
}
/// The difference b - a of two 32-bit values, modulo 2^32, as a zigzag code
/// (small magnitudes, either sign, in few bytes); step() undoes it.
std::uint32_t zigzag_step(std::uint32_t a, std::uint32_t b) {
    const std::uint32_t d = b - a;
    return (d << 1) ^ (0u - (d >> 31));
}
std::uint32_t step(std::uint32_t a, std::uint32_t z) { return a + ((z >> 1) ^ (0u - (z & 1))); }

/// Reads a varint within [p, end); advances p.
class Cursor {
public:
    /// `base`: the payload offset of `begin`, for messages.
    Cursor(const unsigned char* begin, const unsigned char* end, std::uint64_t base)
        : begin_(begin), p_(begin), end_(end), base_(base) {}
    std::uint64_t offset() const { return base_ + std::uint64_t(p_ - begin_); }
    bool done() const { return p_ == end_; }
    std::uint8_t byte(const char* what) {
        if (p_ == end_) fail(std::string("the payload ends inside ") + what);
        return *p_++;
    }
    std::uint32_t varint(const char* what) {
        std::uint64_t v = 0;
        for (int shift = 0; shift < 35; shift += 7) {
            const std::uint8_t b = byte(what);
            v |= std::uint64_t(b & 0x7F) << shift;
            if (!(b & 0x80)) {
                if (v > 0xFFFFFFFFull) fail(std::string(what) + " does not fit 32 bits");
                return static_cast<std::uint32_t>(v);
            }
        }
        fail(std::string(what) + " is a varint longer than 5 bytes");
    }
    std::uint64_t varint64(const char* what) {
        std::uint64_t v = 0;
        for (int shift = 0; shift < 70; shift += 7) {
            const std::uint8_t b = byte(what);
            if (shift == 63 && b > 1) break;
            v |= std::uint64_t(b & 0x7F) << shift;
            if (!(b & 0x80)) return v;
        }
        fail(std::string(what) + " is a varint longer than 64 bits");
    }
    double f64(const char* what) {
        if (end_ - p_ < 8) fail(std::string("the payload ends inside ") + what);
        const double v = get<double>(p_);
        p_ += 8;
        return v;
    }
    [[noreturn]] void fail(const std::string& what) const { throw PayloadError{offset(), what}; }

private:
    const unsigned char* begin_;
    const unsigned char* p_;
    const unsigned char* end_;
    std::uint64_t base_;
};

std::uint64_t encode_v1(std::uint32_t attributes, const ChunkData& c, unsigned char* p) {
    const std::uint64_t vrec = vertex_record_bytes(attributes);
    unsigned char* start = p;
    for (const Vertex& v : c.vertices) {
        std::memset(p, 0, vrec);
        for (int a = 0; a < 3; ++a)
            put<double>(p + 8 * a, v.position[a]);
        put<std::uint64_t>(p + 24, v.key.hi);
        put<std::uint64_t>(p + 32, v.key.lo);
        put<std::uint32_t>(p + 40, v.level);
        for (std::uint32_t a = 0; a < attributes; ++a)
            put<double>(p + 48 + 8 * a, v.attributes[a]);
        p += vrec;
    }
    for (const TetRecord& t : c.tets) {
        for (int k = 0; k < 4; ++k)
            put<std::uint32_t>(p + 4 * k, t.v[k]);
        put<std::uint32_t>(p + 16, t.origin);
        put<std::uint16_t>(p + 20, t.faces);
        put<std::uint16_t>(p + 22, 0);
        p += kTetRecordBytes;
    }
    return std::uint64_t(p - start);
}

unsigned char* encode_origins(const ChunkData& c, std::uint32_t cells, unsigned char* p) {
    p = put_varint(p, static_cast<std::uint32_t>(c.origins.size()));
    std::uint32_t previous = 0;
    for (const OriginTags& o : c.origins) {
        p = put_varint(p, zigzag_step(previous, o.origin));
        p = put_varint(p, o.region);
        p = put_varint64(p, o.element);
        std::uint32_t mask = 0;
        for (int g = 0; g < 4; ++g)
            if (o.faces[g]) mask |= (1u << g) | (o.twins >> g & 1u) << (4 + g);
        *p++ = static_cast<unsigned char>(mask);
        for (int g = 0; g < 4; ++g)
            if (o.faces[g]) p = put_varint(p, o.faces[g]);
        for (std::uint32_t i = 0; i < cells; ++i, p += 8)
            put<double>(p, o.cells[i]);
        previous = o.origin;
    }
    return p;
}

std::uint64_t encode_v2(std::uint32_t attributes, const ChunkData& c, unsigned char* p, bool tagged,
                        std::uint32_t cells) {
    unsigned char* start = p;
    for (const Vertex& v : c.vertices) {
        std::memcpy(p, v.position.data(), 24);
        p += 24;
    }
    for (const Vertex& v : c.vertices) {
        put<std::uint64_t>(p, v.key.hi);
        put<std::uint64_t>(p + 8, v.key.lo);
        p += 16;
    }
    for (const Vertex& v : c.vertices) {
        std::memcpy(p, v.attributes.data(), 8 * attributes);
        p += 8 * attributes;
    }
    for (const Vertex& v : c.vertices)
        p = put_varint(p, v.level);
    TetRecord previous{{0, 0, 0, 0}, 0, 0};
    for (const TetRecord& t : c.tets) {
        std::uint32_t flags = 0, codes = 0;
        for (int f = 0, n = 0; f < 4; ++f) {
            const unsigned code = t.faces >> (4 * f) & 0xFu;
            if (code == kInteriorFace) continue;
            flags |= 1u << f;
            codes |= code << (2 * n++);
        }
        if (t.origin == previous.origin) flags |= kSameOrigin;
        else if (t.origin == previous.origin + 1) flags |= kNextOrigin;
        *p++ = static_cast<unsigned char>(flags);
        if (flags & kFaceBits) *p++ = static_cast<unsigned char>(codes);
        if (!(flags & (kSameOrigin | kNextOrigin))) p = put_varint(p, zigzag_step(previous.origin, t.origin));
        for (int k = 0; k < 4; ++k)
            p = put_varint(p, zigzag_step(previous.v[k], t.v[k]));
        previous = t;
    }
    if (tagged) p = encode_origins(c, cells, p);
    return std::uint64_t(p - start);
}

/// The fields every version stores the same way, checked; `offset` is
/// where the field lies in the payload.
void check_position(const Vertex& v, std::uint64_t i, std::uint64_t offset) {
    for (int a = 0; a < 3; ++a)
        if (!is_coordinate_in_range(v.position[a]))
            throw PayloadError{offset, "vertex " + std::to_string(i) +
                                           (std::isfinite(v.position[a])
                                                ? " has a coordinate beyond +-1e75, tetstream's range"
                                                : " has a non-finite coordinate")};
}

void check_level(const Vertex& v, std::uint64_t i, std::uint64_t offset) {
    if (v.level > kLevelCeiling)
        throw PayloadError{offset, "vertex " + std::to_string(i) + " has level " + std::to_string(v.level) +
                                       " (at most " + std::to_string(kLevelCeiling) + ")"};
}

void reset_derived(Vertex& v) {
    v.input_faces = 0;
    v.size_exponent = kInputSizeExponent;  // the shape rule starts afresh in each refinement
}

void decode_v1(std::uint32_t attributes, const unsigned char* payload, ChunkData& out) {
    const std::uint64_t vrec = vertex_record_bytes(attributes);
    const unsigned char* p = payload;
    for (std::uint64_t i = 0; i < out.vertices.size(); ++i, p += vrec) {
        Vertex& v = out.vertices[i];
        for (int a = 0; a < 3; ++a)
            v.position[a] = get<double>(p + 8 * a);
        v.key.hi = get<std::uint64_t>(p + 24);
        v.key.lo = get<std::uint64_t>(p + 32);
        v.level = get<std::uint32_t>(p + 40);
        v.attributes = {};
        for (std::uint32_t a = 0; a < attributes; ++a)
            v.attributes[a] = get<double>(p + 48 + 8 * a);
        reset_derived(v);
        check_position(v, i, std::uint64_t(p - payload));
        check_level(v, i, std::uint64_t(p - payload));
    }
    for (std::uint64_t i = 0; i < out.tets.size(); ++i, p += kTetRecordBytes) {
        TetRecord& t = out.tets[i];
        for (int c = 0; c < 4; ++c)
            t.v[c] = get<std::uint32_t>(p + 4 * c);
        t.origin = get<std::uint32_t>(p + 16);
        t.faces = get<std::uint16_t>(p + 20);
        for (int c = 0; c < 4; ++c)
            if (t.v[c] >= out.vertices.size())
                throw PayloadError{std::uint64_t(p - payload), "tetrahedron " + std::to_string(i) +
                                                                   " refers to vertex " + std::to_string(t.v[c]) +
                                                                   " of " + std::to_string(out.vertices.size())};
        for (int f = 0; f < 4; ++f) {
            const unsigned code = t.faces >> (4 * f) & 0xFu;
            if (code > 3 && code != kInteriorFace)
                throw PayloadError{std::uint64_t(p - payload), "tetrahedron " + std::to_string(i) + " has a bad face code"};
        }
    }
}

/// Version 3's origin table: strictly increasing origins, tags only where
/// marked, twins only on tagged faces, and an entry for every origin a
/// record names.
void decode_origins(Cursor& at, std::uint32_t cells, ChunkData& out) {
    const std::uint32_t n = at.varint("the origin count");
    if (n > out.tets.size())
        at.fail(std::to_string(n) + " origin entries for " + std::to_string(out.tets.size()) + " tetrahedra");
    out.origins.resize(n);
    std::uint32_t previous = 0;
    for (std::uint32_t i = 0; i < n; ++i) {
        OriginTags& o = out.origins[i];
        o.origin = step(previous, at.varint("an origin entry"));
        if (i > 0 && o.origin <= previous) at.fail("origin entry " + std::to_string(i) + " is out of order");
        o.region = at.varint("a region");
        o.element = at.varint64("an element number");
        const std::uint32_t mask = at.byte("an origin entry");
        if ((mask >> 4) & ~mask & 0xFu)
            at.fail("origin entry " + std::to_string(i) + " marks an untagged face as shared");
        o.twins = static_cast<std::uint8_t>(mask >> 4);
        for (int g = 0; g < 4; ++g) {
            o.faces[g] = mask >> g & 1u ? at.varint("a face tag") : 0;
            if (mask >> g & 1u && o.faces[g] == 0) at.fail("origin entry " + std::to_string(i) + " has face tag 0");
        }
        o.cells = {};
        for (std::uint32_t c = 0; c < cells; ++c) {
            o.cells[c] = at.f64("a cell value");
            if (!std::isfinite(o.cells[c]))
                at.fail("origin entry " + std::to_string(i) + " has a non-finite cell value");
        }
        previous = o.origin;
    }
    if (const std::string fault = origin_table_fault(out); !fault.empty()) at.fail(fault);
}

void decode_v2(std::uint32_t attributes, const unsigned char* payload, std::uint64_t bytes, ChunkData& out, bool tagged,
               std::uint32_t cells) {
    const std::uint64_t vc = out.vertices.size();
    const unsigned char* p = payload;
    for (std::uint64_t i = 0; i < vc; ++i, p += 24)
        std::memcpy(out.vertices[i].position.data(), p, 24);
    for (std::uint64_t i = 0; i < vc; ++i, p += 16) {
        out.vertices[i].key.hi = get<std::uint64_t>(p);
        out.vertices[i].key.lo = get<std::uint64_t>(p + 8);
    }
    for (std::uint64_t i = 0; i < vc; ++i, p += 8 * attributes) {
        out.vertices[i].attributes = {};
        std::memcpy(out.vertices[i].attributes.data(), p, 8 * attributes);
    }
    for (std::uint64_t i = 0; i < vc; ++i)  // positions: at 24 i
        check_position(out.vertices[i], i, 24 * i);
    // The fixed fields fit (the reader checked the least bytes); varints follow.
    Cursor at(p, payload + bytes, std::uint64_t(p - payload));
    for (std::uint64_t i = 0; i < vc; ++i) {
        Vertex& v = out.vertices[i];
        const std::uint64_t offset = at.offset();
        v.level = at.varint("a vertex level");
        reset_derived(v);
        check_level(v, i, offset);
    }
    TetRecord previous{{0, 0, 0, 0}, 0, 0};
    for (std::uint64_t i = 0; i < out.tets.size(); ++i) {
        TetRecord& t = out.tets[i];
        const std::uint32_t flags = at.byte("a tetrahedron record");
        if (flags > 0x3F || (flags & kSameOrigin && flags & kNextOrigin))
            at.fail("tetrahedron " + std::to_string(i) + " has unknown flags " + std::to_string(flags));
        const std::uint32_t codes = flags & kFaceBits ? at.byte("a tetrahedron record") : 0;
        t.faces = 0;
        for (int f = 0, n = 0; f < 4; ++f)
            t.faces |= static_cast<std::uint16_t>((flags >> f & 1 ? codes >> (2 * n++) & 3u : kInteriorFace) << (4 * f));
        if (flags & kFaceBits && codes >> (2 * std::popcount(flags & kFaceBits)) != 0)
            at.fail("tetrahedron " + std::to_string(i) + " has face codes for faces it does not mark");
        t.origin = flags & kSameOrigin   ? previous.origin
                   : flags & kNextOrigin ? previous.origin + 1
                                         : step(previous.origin, at.varint("an origin"));
        for (int c = 0; c < 4; ++c) {
            t.v[c] = step(previous.v[c], at.varint("a vertex index"));
            if (t.v[c] >= vc)
                at.fail("tetrahedron " + std::to_string(i) + " refers to vertex " + std::to_string(t.v[c]) + " of " +
                        std::to_string(vc));
        }
        previous = t;
    }
    out.origins.clear();
    if (tagged) decode_origins(at, cells, out);
    if (!at.done()) at.fail(std::to_string(bytes - at.offset()) + " bytes are left after the last tetrahedron");
}

}  // namespace

std::string cell_values_fault(const ChunkData& chunk, std::uint32_t cells) {
    const auto& table = chunk.origins;
    for (std::size_t i = 0; i < table.size(); ++i)
        for (std::uint32_t c = 0; c < std::uint32_t(kMaxCellValues); ++c)
            if (c < cells ? !std::isfinite(table[i].cells[c]) : table[i].cells[c] != 0)
                return "origin entry " + std::to_string(i) + " has cell value " + std::to_string(c) +
                       (c < cells ? " not finite" : " past the file's " + std::to_string(cells));
    return {};
}

std::string origin_table_fault(const ChunkData& chunk) {
    const auto& table = chunk.origins;
    for (std::size_t i = 1; i < table.size(); ++i)
        if (table[i].origin <= table[i - 1].origin) return "origin entry " + std::to_string(i) + " is out of order";
    // Records name their origins in runs, mostly in order: a cursor that
    // moves with them, and a search where one jumps back.
    std::size_t at = 0;
    for (std::size_t t = 0; t < chunk.tets.size(); ++t) {
        const std::uint32_t origin = chunk.tets[t].origin;
        if (at < table.size() && table[at].origin < origin) ++at;
        if (at < table.size() && table[at].origin == origin) continue;
        const OriginTags* found = find_origin(chunk, origin);
        if (!found)
            return "tetrahedron " + std::to_string(t) + "'s origin " + std::to_string(origin) +
                   " has no entry in the origin table";
        at = static_cast<std::size_t>(found - table.data());
    }
    return {};
}

std::uint64_t payload_most_bytes(std::uint32_t major, std::uint32_t attributes, std::uint64_t vertices,
                                 std::uint64_t tets, std::uint32_t cells) {
    if (major == 1) return vertices * vertex_record_bytes(attributes) + tets * kTetRecordBytes;
    const std::uint64_t table = major == 3 ? 5 + tets * (kMostOriginBytes + 8 * std::uint64_t(cells)) : 0;
    return vertices * (40 + 8 * std::uint64_t(attributes) + kMostLevelBytes) + tets * kMostTetBytes + table;
}

std::uint64_t payload_least_bytes(std::uint32_t major, std::uint32_t attributes, std::uint64_t vertices,
                                  std::uint64_t tets, std::uint32_t cells) {
    if (major == 1) return payload_most_bytes(1, attributes, vertices, tets);
    const std::uint64_t table = major == 3 ? 1 + (tets ? kLeastOriginBytes + 8 * std::uint64_t(cells) : 0) : 0;
    return vertices * (40 + 8 * std::uint64_t(attributes) + 1) + tets * kLeastTetBytes + table;
}

std::uint64_t encode_payload(std::uint32_t major, std::uint32_t attributes, const ChunkData& chunk, unsigned char* out,
                             std::uint32_t cells) {
    return major == 1 ? encode_v1(attributes, chunk, out) : encode_v2(attributes, chunk, out, major == 3, cells);
}

void decode_payload(std::uint32_t major, std::uint32_t attributes, const unsigned char* payload, std::uint64_t bytes,
                    ChunkData& out, std::uint32_t cells) {
    if (major == 1) {
        decode_v1(attributes, payload, out);
        out.origins.clear();
    } else {
        decode_v2(attributes, payload, bytes, out, major == 3, cells);
    }
}

}  // namespace tetstream::detail
