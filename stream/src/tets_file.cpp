// tetstream — the chunked tetrahedron file; see tets_file.h and docs/format.md.
#include "tetstream/stream/tets_file.h"

#define XXH_STATIC_LINKING_ONLY  // XXH3_state_t on the stack
#include <xxhash.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "tetstream/core/compensated_sum.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/refine.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/dataset.h"

#include "chunk_payload.h"
#include "little_endian.h"

static_assert(std::endian::native == std::endian::little, "the .tets codec assumes a little-endian host");

namespace tetstream {
namespace {

constexpr unsigned char kFileMagic[8] = {0x89, 'T', 'E', 'T', 'S', 0x0D, 0x0A, 0x1A};
constexpr unsigned char kChunkMagic[4] = {'C', 'H', 'N', 'K'};
constexpr unsigned char kTrailerMagic[8] = {'T', 'E', 'T', 'S', '-', 'E', 'N', 'D'};

using detail::get;
using detail::put;

/// A chunk's checksum (docs/format.md): XXH3 of its header before the
/// checksum field and of its payload.
std::uint64_t chunk_checksum(const unsigned char* chunk, std::uint64_t payload_bytes) {
    XXH3_state_t state;
    XXH3_64bits_reset(&state);
    XXH3_64bits_update(&state, chunk, 56);
    XXH3_64bits_update(&state, chunk + kChunkHeaderBytes, payload_bytes);
    return XXH3_64bits_digest(&state);
}

/// The reader's errors: the file (a dataset's part, where it is one), the place, the fault.
[[noreturn]] void format_fault(const std::string& file, const std::string& where, std::uint64_t offset,
                               const std::string& what) {
    throw FormatError(file + ": " + where + ", byte " + std::to_string(offset) + ": " + what);
}

/// A tagged file's tag list, the block after its header: a u32 count, then
/// per tag its dimension, tag and name's length (u32 each) and the name;
/// in 3.1, then a u32 count of cell values and each one's name's length
/// (u32) and name.
std::vector<unsigned char> encode_tag_names(const TetsHeader& h) {
    std::vector<unsigned char> out(4);
    const auto put_name = [&out](const std::string& name) {
        const std::size_t at = out.size();
        out.resize(at + 4 + name.size());
        put<std::uint32_t>(out.data() + at, static_cast<std::uint32_t>(name.size()));
        std::memcpy(out.data() + at + 4, name.data(), name.size());
    };
    put<std::uint32_t>(out.data(), static_cast<std::uint32_t>(h.tag_names.size()));
    for (const TagName& n : h.tag_names) {
        const std::size_t at = out.size();
        out.resize(at + 8);
        put<std::uint32_t>(out.data() + at, n.dimension);
        put<std::uint32_t>(out.data() + at + 4, n.tag);
        put_name(n.name);
    }
    if (h.cell_names.empty()) return out;
    const std::size_t at = out.size();
    out.resize(at + 4);
    put<std::uint32_t>(out.data() + at, static_cast<std::uint32_t>(h.cell_names.size()));
    for (const std::string& name : h.cell_names)
        put_name(name);
    return out;
}

/// What is wrong with a file's cell value names, or "".
std::string cell_names_fault(const std::vector<std::string>& names) {
    if (names.size() > std::size_t(kMaxCellValues))
        return std::to_string(names.size()) + " cell values (at most " + std::to_string(kMaxCellValues) + ")";
    for (std::size_t i = 0; i < names.size(); ++i) {
        const std::string& n = names[i];
        if (n.empty() || n.size() > std::size_t(kMaxAttributeNameBytes) || n.find('\0') != std::string::npos)
            return "cell value " + std::to_string(i) + "'s name is empty, longer than " +
                   std::to_string(kMaxAttributeNameBytes) + " bytes or holds a NUL";
        if (std::find(names.begin(), names.begin() + std::ptrdiff_t(i), n) != names.begin() + std::ptrdiff_t(i))
            return "cell value " + std::to_string(i) + "'s name '" + n + "' is repeated";
    }
    return {};
}

/// What is wrong with a tag list, or "".
std::string tag_names_fault(const std::vector<TagName>& names) {
    if (names.size() > kMaxTagNames)
        return std::to_string(names.size()) + " tags (at most " + std::to_string(kMaxTagNames) + ")";
    for (std::size_t i = 0; i < names.size(); ++i) {
        const TagName& n = names[i];
        const std::string which = "tag " + std::to_string(i);
        if (n.dimension != 2 && n.dimension != 3)
            return which + " has dimension " + std::to_string(n.dimension) + " (2 or 3)";
        if (n.tag == 0) return which + " is 0, which means none";
        if (n.name.size() > kMaxTagNameBytes || n.name.find('\0') != std::string::npos)
            return which + "'s name is longer than " + std::to_string(kMaxTagNameBytes) + " bytes or holds a NUL";
        if (i > 0 && std::tie(names[i - 1].dimension, names[i - 1].tag) >= std::tie(n.dimension, n.tag))
            return which + " is out of order (by dimension, then tag) or repeated";
    }
    return {};
}

void encode_header(const TetsHeader& h, unsigned char* out) {
    std::memset(out, 0, kFileHeaderBytes);
    std::memcpy(out, kFileMagic, 8);
    put<std::uint32_t>(out + 8, h.version_major);
    put<std::uint32_t>(out + 12, h.version_minor);
    put<std::uint32_t>(out + 16, static_cast<std::uint32_t>(kFileHeaderBytes));
    put<std::uint32_t>(out + 20, static_cast<std::uint32_t>(h.kind));
    put<std::uint32_t>(out + 24, h.attribute_count);
    if (h.version_major == 1) {  // version 2's records have no fixed size: 0
        put<std::uint32_t>(out + 28, static_cast<std::uint32_t>(vertex_record_bytes(h.attribute_count)));
        put<std::uint32_t>(out + 32, static_cast<std::uint32_t>(kTetRecordBytes));
    }
    for (std::uint32_t a = 0; a < h.attribute_count; ++a)
        std::memcpy(out + 40 + 32 * a, h.attribute_names[a].data(),
                    std::min<std::size_t>(h.attribute_names[a].size(), kMaxAttributeNameBytes));
    std::memcpy(out + 168, h.generator.data(), std::min<std::size_t>(h.generator.size(), 191));
    if (h.version_major == kTetsTaggedVersionMajor) {
        const std::vector<unsigned char> names = encode_tag_names(h);
        put<std::uint64_t>(out + 360, names.size());
        put<std::uint64_t>(out + 368, XXH3_64bits(names.data(), names.size()));
    }
    put<std::uint64_t>(out + 504, XXH3_64bits(out, 504));
}

void encode_trailer(const TetsSummary& s, std::uint64_t index_offset, std::uint64_t index_checksum,
                    std::uint64_t file_bytes, unsigned char* out) {
    std::memset(out, 0, kTrailerBytes);
    put<std::uint64_t>(out + 0, index_offset);
    put<std::uint64_t>(out + 8, s.chunk_count);
    put<std::uint64_t>(out + 16, s.tet_count);
    put<std::uint64_t>(out + 24, s.vertex_records);
    put<std::uint64_t>(out + 32, s.source_chunk_count);
    for (int a = 0; a < 3; ++a) {
        put<double>(out + 40 + 8 * a, s.bbox_min[a]);
        put<double>(out + 64 + 8 * a, s.bbox_max[a]);
    }
    put<double>(out + 88, s.volume);
    put<std::uint64_t>(out + 96, s.digest);
    put<std::uint64_t>(out + 104, index_checksum);
    put<std::uint64_t>(out + 112, file_bytes);
    std::memcpy(out + 144, kTrailerMagic, 8);
    put<std::uint64_t>(out + 152, XXH3_64bits(out, 152));
}

void encode_entry(const ChunkEntry& e, unsigned char* out) {
    put<std::uint64_t>(out + 0, e.offset);
    put<std::uint64_t>(out + 8, e.bytes);
    put<std::uint64_t>(out + 16, e.vertex_count);
    put<std::uint64_t>(out + 24, e.tet_count);
    put<std::uint64_t>(out + 32, e.source_chunk);
    put<std::uint64_t>(out + 40, e.sequence);
    put<std::uint64_t>(out + 48, e.checksum);
}

ChunkEntry decode_entry(const unsigned char* in) {
    ChunkEntry e;
    e.offset = get<std::uint64_t>(in + 0);
    e.bytes = get<std::uint64_t>(in + 8);
    e.vertex_count = get<std::uint64_t>(in + 16);
    e.tet_count = get<std::uint64_t>(in + 24);
    e.source_chunk = get<std::uint64_t>(in + 32);
    e.sequence = get<std::uint64_t>(in + 40);
    e.checksum = get<std::uint64_t>(in + 48);
    return e;
}

bool canonical_less(const ChunkEntry& a, const ChunkEntry& b) {
    return a.source_chunk != b.source_chunk ? a.source_chunk < b.source_chunk : a.sequence < b.sequence;
}

std::string fixed_string(const unsigned char* p, std::size_t n) {
    std::size_t len = 0;
    while (len < n && p[len] != 0)
        ++len;
    return std::string(reinterpret_cast<const char*>(p), len);
}

}  // namespace

std::uint64_t chunk_digest(std::uint64_t source_chunk, std::uint64_t sequence, std::uint64_t checksum) {
    const std::uint64_t words[3] = {source_chunk, sequence, checksum};
    return XXH3_64bits(words, sizeof words);
}

// ---------------------------------------------------------------------------

TetsWriter::TetsWriter(std::string path, const TetsHeader& header) : path_(std::move(path)), header_(header) {
    if (header_.attribute_count > kMaxVertexAttributes)
        throw SettingError("at most " + std::to_string(kMaxVertexAttributes) + " vertex attributes");
    if (header_.version_major < kTetsOldestVersionMajor || header_.version_major > kTetsNewestVersionMajor)
        throw SettingError("format version " + std::to_string(header_.version_major) + " cannot be written (" +
                           std::to_string(kTetsOldestVersionMajor) + " to " + std::to_string(kTetsNewestVersionMajor) +
                           ")");
    if (header_.tagged && header_.version_major == 1)
        throw SettingError("format version 1 cannot hold tags: a tagged file is version 3");
    if (!header_.tagged && header_.version_major == kTetsTaggedVersionMajor)
        throw SettingError("format version 3 is the tagged format: a file without tags is version 1 or 2");
    if (header_.tagged) header_.version_major = kTetsTaggedVersionMajor;
    if (!header_.tagged) header_.tag_names.clear();
    if (!header_.tagged && !header_.cell_names.empty())
        throw SettingError(path_ + ": cell values need a tagged file (format 3.1)");
    if (const std::string fault = tag_names_fault(header_.tag_names); !fault.empty())
        throw SettingError(path_ + ": " + fault);
    if (const std::string fault = cell_names_fault(header_.cell_names); !fault.empty())
        throw SettingError(path_ + ": " + fault);
    header_.version_minor = header_.cell_names.empty() ? kTetsVersionMinor : kTetsCellValuesVersionMinor;
    file_ = std::make_unique<AtomicOutputFile>(path_);
    unsigned char h[kFileHeaderBytes];
    encode_header(header_, h);
    write_bytes(h, sizeof h);
    if (header_.tagged) {
        const std::vector<unsigned char> names = encode_tag_names(header_);
        write_bytes(names.data(), names.size());
    }
    summary_.bbox_min = {INFINITY, INFINITY, INFINITY};
    summary_.bbox_max = {-INFINITY, -INFINITY, -INFINITY};
}

TetsWriter::~TetsWriter() = default;  // an unfinished file_ removes its temporary

void TetsWriter::write_bytes(const void* data, std::size_t n) {
    file_->write(data, n);
    offset_ += n;
}

std::uint64_t TetsWriter::bytes_written() const {
    std::lock_guard lock(mutex_);
    return offset_;
}

TetsWriter::Buffer TetsWriter::take_buffer(std::size_t bytes) {
    Buffer b;
    {
        std::lock_guard lock(mutex_);
        if (!spare_buffers_.empty()) {
            b = std::move(spare_buffers_.back());
            spare_buffers_.pop_back();
        }
    }
    if (b.capacity < bytes) {
        b.data.reset(new unsigned char[bytes]);
        b.capacity = bytes;
    }
    return b;
}

ChunkEntry TetsWriter::append_chunk(const ChunkData& chunk) {
    const std::uint32_t attributes = header_.attribute_count;
    const std::uint64_t vc = chunk.vertices.size(), tc = chunk.tets.size();
    if (vc > kMaxChunkVertices || tc > kMaxChunkTets)
        throw SettingError(path_ + ": chunk too large (" + std::to_string(vc) + " vertices, " +
                                    std::to_string(tc) + " tetrahedra)");
    for (const TetRecord& t : chunk.tets)
        for (int k = 0; k < 4; ++k)
            if (t.v[k] >= vc)
                throw SettingError(path_ + ": tetrahedron refers to vertex " + std::to_string(t.v[k]) +
                                   " of a chunk with " + std::to_string(vc));
    const auto cells = static_cast<std::uint32_t>(header_.cell_names.size());
    if (header_.tagged) {
        if (const std::string fault = detail::origin_table_fault(chunk); !fault.empty())
            throw SettingError(path_ + ": " + fault);
        if (const std::string fault = detail::cell_values_fault(chunk, cells); !fault.empty())
            throw SettingError(path_ + ": " + fault);
    }
    Buffer buf =
        take_buffer(kChunkHeaderBytes + detail::payload_most_bytes(header_.version_major, attributes, vc, tc, cells));
    unsigned char* h = buf.data.get();
    const std::uint64_t payload =
        detail::encode_payload(header_.version_major, attributes, chunk, h + kChunkHeaderBytes, cells);
    const std::size_t bytes = kChunkHeaderBytes + payload;
    std::memcpy(h, kChunkMagic, 4);
    put<std::uint32_t>(h + 4, attributes);
    put<std::uint64_t>(h + 8, vc);
    put<std::uint64_t>(h + 16, tc);
    put<std::uint64_t>(h + 24, chunk.source_chunk);
    put<std::uint64_t>(h + 32, chunk.sequence);
    put<std::uint64_t>(h + 40, payload);
    put<std::uint64_t>(h + 48, 0);
    const std::uint64_t checksum = chunk_checksum(h, payload);
    put<std::uint64_t>(h + 56, checksum);
    const ChunkEntry e = write_chunk(chunk, h, bytes, checksum);
    std::lock_guard lock(mutex_);
    spare_buffers_.push_back(std::move(buf));
    return e;
}

ChunkEntry TetsWriter::append_encoded_chunk(const ChunkData& chunk, const std::vector<unsigned char>& bytes) {
    const unsigned char* h = bytes.data();
    if (bytes.size() < kChunkHeaderBytes || std::memcmp(h, kChunkMagic, 4) != 0 ||
        get<std::uint32_t>(h + 4) != header_.attribute_count || get<std::uint64_t>(h + 8) != chunk.vertices.size() ||
        get<std::uint64_t>(h + 16) != chunk.tets.size() || get<std::uint64_t>(h + 24) != chunk.source_chunk ||
        get<std::uint64_t>(h + 32) != chunk.sequence || get<std::uint64_t>(h + 40) != bytes.size() - kChunkHeaderBytes)
        throw SettingError(path_ + ": an encoded chunk that does not match its content or this file's attributes");
    return write_chunk(chunk, h, bytes.size(), get<std::uint64_t>(h + 56));
}

ChunkEntry TetsWriter::write_chunk(const ChunkData& chunk, const unsigned char* bytes, std::size_t n,
                                   std::uint64_t checksum) {
    std::array<double, 3> lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    for (const Vertex& v : chunk.vertices)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], v.position[a]);
            hi[a] = std::max(hi[a], v.position[a]);
        }
    CompensatedSum volume;
    for (const TetRecord& t : chunk.tets)
        volume.add(signed_volume(chunk.vertices[t.v[0]].position, chunk.vertices[t.v[1]].position,
                                 chunk.vertices[t.v[2]].position, chunk.vertices[t.v[3]].position));
    const std::uint64_t vc = chunk.vertices.size(), tc = chunk.tets.size();
    std::lock_guard lock(mutex_);
    if (finished_) throw std::logic_error("TetsWriter::append_chunk after finish");
    ChunkEntry e{offset_, n, vc, tc, chunk.source_chunk, chunk.sequence, checksum};
    write_bytes(bytes, n);
    index_.push_back(e);
    summary_.chunk_count += 1;
    summary_.tet_count += tc;
    summary_.vertex_records += vc;
    for (int a = 0; a < 3; ++a) {
        summary_.bbox_min[a] = std::min(summary_.bbox_min[a], lo[a]);
        summary_.bbox_max[a] = std::max(summary_.bbox_max[a], hi[a]);
    }
    // Volumes are added per chunk in arrival order; to keep the trailer
    // independent of thread timing, the total is recomputed in index order
    // in finish() from these per-chunk sums.
    chunk_volumes_.emplace_back(e.source_chunk, e.sequence, volume.value());
    summary_.digest += chunk_digest(e.source_chunk, e.sequence, checksum);
    return e;
}

TetsSummary TetsWriter::finish(std::uint64_t source_chunk_count) {
    std::lock_guard lock(mutex_);
    if (finished_) throw std::logic_error("TetsWriter::finish called twice");
    std::sort(index_.begin(), index_.end(), canonical_less);
    for (std::size_t i = 1; i < index_.size(); ++i)
        if (!canonical_less(index_[i - 1], index_[i]))
            throw std::logic_error(path_ + ": two chunks with source chunk " + std::to_string(index_[i].source_chunk) +
                                   " and sequence " + std::to_string(index_[i].sequence));
    std::sort(chunk_volumes_.begin(), chunk_volumes_.end());
    CompensatedSum volume;
    for (const auto& [source, sequence, v] : chunk_volumes_)
        volume.add(v);
    summary_.volume = volume.value();
    summary_.source_chunk_count = source_chunk_count;
    if (summary_.chunk_count == 0) summary_.bbox_min = summary_.bbox_max = {0, 0, 0};

    const std::uint64_t index_offset = offset_;
    std::vector<unsigned char> index(index_.size() * kIndexEntryBytes);
    for (std::size_t i = 0; i < index_.size(); ++i)
        encode_entry(index_[i], index.data() + i * kIndexEntryBytes);
    write_bytes(index.data(), index.size());
    unsigned char t[kTrailerBytes];
    encode_trailer(summary_, index_offset, XXH3_64bits(index.data(), index.size()), offset_ + kTrailerBytes, t);
    write_bytes(t, sizeof t);
    file_->commit();
    finished_ = true;
    return summary_;
}

// ---------------------------------------------------------------------------

std::string hex_digest(std::uint64_t v) {
    char s[24];
    std::snprintf(s, sizeof s, "%016llx", static_cast<unsigned long long>(v));
    return s;
}

TetsReader::TetsReader(std::string path) : path_(std::move(path)), file_path_(path_) {
    // A FIFO would block the open and a device has no size: only regular
    // files, or a dataset's directory.
    std::error_code kind_error;
    const auto type = std::filesystem::status(path_, kind_error).type();
    if (!kind_error && type == std::filesystem::file_type::directory) {
        open_dataset();
        return;
    }
    if (!kind_error && type != std::filesystem::file_type::regular)
        throw IoError(path_ + ": not a regular file (a " +
                      (type == std::filesystem::file_type::fifo ? std::string("FIFO") : std::string("device or socket")) +
                      ")");
    open_file();
    parts_.push_back({path_, file_bytes_, 0, index_.size(), header_.version_major});
}

void TetsReader::open_dataset() {
    dataset_ = true;
    const DatasetManifest m = read_manifest(path_);
    std::vector<std::uint64_t> missing;
    CompensatedSum volume;
    summary_.bbox_min = {INFINITY, INFINITY, INFINITY};
    summary_.bbox_max = {-INFINITY, -INFINITY, -INFINITY};
    header_.kind = TetsKind::leaves;
    for (std::uint64_t u = 0; u < m.units.size(); ++u) {
        const std::string part_file = part_path(path_, u);
        std::error_code ec;
        if (!std::filesystem::exists(part_file, ec)) {
            missing.push_back(u);
            continue;
        }
        const TetsReader part(part_file);
        if (const std::string fault = part_fault(m, u, part); !fault.empty())
            throw FormatError(part_file + ": " + fault);
        const TetsHeader& h = part.header();
        if (parts_.empty()) {
            header_ = h;
        } else if (h.attribute_count != header_.attribute_count || h.attribute_names != header_.attribute_names) {
            throw FormatError(part_file + ": its vertex attributes differ from " + parts_.front().path + "'s");
        } else if (h.tagged != header_.tagged || h.tag_names != header_.tag_names) {
            throw FormatError(part_file + ": its tags differ from " + parts_.front().path + "'s");
        } else if (h.cell_names != header_.cell_names) {
            throw FormatError(part_file + ": its cell values differ from " + parts_.front().path + "'s");
        }
        parts_.push_back({part_file, part.parts_.front().bytes, index_.size(), part.chunk_count(), h.version_major});
        index_.insert(index_.end(), part.index().begin(), part.index().end());
        const TetsSummary& s = part.summary();
        summary_.tet_count += s.tet_count;
        summary_.vertex_records += s.vertex_records;
        summary_.digest += s.digest;
        volume.add(s.volume);
        for (int a = 0; a < 3 && s.chunk_count; ++a) {
            summary_.bbox_min[a] = std::min(summary_.bbox_min[a], s.bbox_min[a]);
            summary_.bbox_max[a] = std::max(summary_.bbox_max[a], s.bbox_max[a]);
        }
    }
    if (!missing.empty())
        throw FormatError(path_ + ": incomplete dataset: " + std::to_string(missing.size()) + " of " +
                          std::to_string(m.units.size()) + " units have no part (units " + unit_list(missing) +
                          "): run the shards that make them; tetstream info lists what is there");
    summary_.chunk_count = index_.size();
    summary_.source_chunk_count = m.input_chunks;
    summary_.volume = volume.value();
    if (index_.empty()) summary_.bbox_min = summary_.bbox_max = {0, 0, 0};
    if (!parts_.empty()) open_part(0);
}

void TetsReader::open_part(std::size_t p) {
    file_.reset(std::fopen(parts_[p].path.c_str(), "rb"));
    if (!file_) throw IoError(parts_[p].path + ": cannot open: " + std::strerror(errno));
    open_part_ = p;
    file_path_ = parts_[p].path;
    file_bytes_ = parts_[p].bytes;
}

void TetsReader::open_file() {
    file_.reset(std::fopen(path_.c_str(), "rb"));
    if (!file_) throw IoError(path_ + ": cannot open: " + std::strerror(errno));
    std::error_code ec;
    file_bytes_ = std::filesystem::file_size(path_, ec);
    if (ec) throw IoError(path_ + ": cannot stat: " + ec.message());
    if (file_bytes_ < kFileHeaderBytes)
        fail("header", 0,
             "file is " + std::to_string(file_bytes_) + " bytes, shorter than the " + std::to_string(kFileHeaderBytes) +
                 "-byte header: not a .tets file or truncated");
    unsigned char h[kFileHeaderBytes];
    read_at(0, h, sizeof h, "header");
    if (std::memcmp(h, kFileMagic, 8) != 0) fail("header", 0, "bad magic: not a .tets file");
    // The checksum first: a damaged header is damage, not a new version.
    if (get<std::uint64_t>(h + 504) != XXH3_64bits(h, 504))
        fail("header", 504, "header checksum mismatch: the header is damaged");
    const auto major = get<std::uint32_t>(h + 8);
    if (major < kTetsOldestVersionMajor || major > kTetsNewestVersionMajor)
        fail("header", 8,
             "format version " + std::to_string(major) + " is not supported (this reader: " +
                 std::to_string(kTetsOldestVersionMajor) + " to " + std::to_string(kTetsNewestVersionMajor) + ")");
    header_.version_major = major;
    header_.version_minor = get<std::uint32_t>(h + 12);
    if (get<std::uint32_t>(h + 16) != kFileHeaderBytes) fail("header", 16, "unexpected header size");
    const auto kind = get<std::uint32_t>(h + 20);
    if (kind > 1) fail("header", 20, "unknown file kind " + std::to_string(kind));
    header_.kind = static_cast<TetsKind>(kind);
    header_.attribute_count = get<std::uint32_t>(h + 24);
    if (header_.attribute_count > kMaxVertexAttributes)
        fail("header", 24,
             std::to_string(header_.attribute_count) + " vertex attributes (at most " +
                 std::to_string(kMaxVertexAttributes) + ")");
    const bool fixed = major == 1;
    if (get<std::uint32_t>(h + 28) != (fixed ? vertex_record_bytes(header_.attribute_count) : 0) ||
        get<std::uint32_t>(h + 32) != (fixed ? kTetRecordBytes : 0))
        fail("header", 28, "record sizes do not match the attribute count and the version");
    for (std::uint32_t a = 0; a < header_.attribute_count; ++a)
        header_.attribute_names[a] = fixed_string(h + 40 + 32 * a, 32);
    header_.generator = fixed_string(h + 168, 192);
    header_.tagged = major == kTetsTaggedVersionMajor;
    std::uint64_t data_start = kFileHeaderBytes;
    if (header_.tagged) data_start += read_tag_names(get<std::uint64_t>(h + 360), get<std::uint64_t>(h + 368));

    if (file_bytes_ < kFileHeaderBytes + kTrailerBytes)
        fail("trailer", file_bytes_, "incomplete file: too short for a trailer (the writer did not finish, or the file was cut short)");
    unsigned char t[kTrailerBytes];
    const std::uint64_t trailer_at = file_bytes_ - kTrailerBytes;
    read_at(trailer_at, t, sizeof t, "trailer");
    if (std::memcmp(t + 144, kTrailerMagic, 8) != 0)
        fail("trailer", trailer_at, "incomplete file: no valid trailer at its end (the writer did not finish, or the file was cut short)");
    if (get<std::uint64_t>(t + 152) != XXH3_64bits(t, 152)) fail("trailer", trailer_at, "trailer checksum mismatch");
    if (get<std::uint64_t>(t + 112) != file_bytes_)
        fail("trailer", trailer_at,
             "file is " + std::to_string(file_bytes_) + " bytes, the trailer says " +
                 std::to_string(get<std::uint64_t>(t + 112)));
    const auto index_offset = get<std::uint64_t>(t + 0);
    summary_.chunk_count = get<std::uint64_t>(t + 8);
    summary_.tet_count = get<std::uint64_t>(t + 16);
    summary_.vertex_records = get<std::uint64_t>(t + 24);
    summary_.source_chunk_count = get<std::uint64_t>(t + 32);
    for (int a = 0; a < 3; ++a) {
        summary_.bbox_min[a] = get<double>(t + 40 + 8 * a);
        summary_.bbox_max[a] = get<double>(t + 64 + 8 * a);
    }
    summary_.volume = get<double>(t + 88);
    summary_.digest = get<std::uint64_t>(t + 96);
    if (summary_.chunk_count > (trailer_at - kFileHeaderBytes) / kIndexEntryBytes ||
        index_offset != trailer_at - summary_.chunk_count * kIndexEntryBytes || index_offset < data_start)
        fail("trailer", trailer_at,
             "index of " + std::to_string(summary_.chunk_count) + " chunks at byte " + std::to_string(index_offset) +
                 " does not fit the file");
    std::vector<unsigned char> index(summary_.chunk_count * kIndexEntryBytes);
    read_at(index_offset, index.data(), index.size(), "index");
    if (XXH3_64bits(index.data(), index.size()) != get<std::uint64_t>(t + 104))
        fail("index", index_offset, "index checksum mismatch");
    index_.resize(summary_.chunk_count);
    std::uint64_t tets = 0, vertices = 0, digest = 0;
    const auto cells = static_cast<std::uint32_t>(header_.cell_names.size());
    for (std::uint64_t k = 0; k < summary_.chunk_count; ++k) {
        const ChunkEntry e = decode_entry(index.data() + k * kIndexEntryBytes);
        const std::string where = "index entry " + std::to_string(k);
        const std::uint64_t at = index_offset + k * kIndexEntryBytes;
        if (e.vertex_count > kMaxChunkVertices || e.tet_count > kMaxChunkTets)
            fail(where, at, "chunk counts exceed the limits");
        const std::uint64_t least =
            detail::payload_least_bytes(major, header_.attribute_count, e.vertex_count, e.tet_count, cells);
        const std::uint64_t most =
            detail::payload_most_bytes(major, header_.attribute_count, e.vertex_count, e.tet_count, cells);
        if (e.bytes < kChunkHeaderBytes || e.bytes - kChunkHeaderBytes < least || e.bytes - kChunkHeaderBytes > most)
            fail(where, at, "chunk size does not match its counts");
        if (e.offset < data_start || e.offset > index_offset || e.bytes > index_offset - e.offset)
            fail(where, at, "chunk at byte " + std::to_string(e.offset) + " lies outside the data area");
        if (k > 0 && !canonical_less(index_[k - 1], e)) fail(where, at, "index is not in canonical order");
        index_[k] = e;
        tets += e.tet_count;
        vertices += e.vertex_count;
        digest += chunk_digest(e.source_chunk, e.sequence, e.checksum);
    }
    if (tets != summary_.tet_count || vertices != summary_.vertex_records || digest != summary_.digest)
        fail("trailer", trailer_at, "totals or digest do not match the index");
    std::vector<ChunkEntry> by_offset = index_;
    std::sort(by_offset.begin(), by_offset.end(),
              [](const ChunkEntry& a, const ChunkEntry& b) { return a.offset < b.offset; });
    for (std::size_t k = 1; k < by_offset.size(); ++k)
        if (by_offset[k - 1].offset + by_offset[k - 1].bytes > by_offset[k].offset)
            fail("index", index_offset,
                 "chunks at bytes " + std::to_string(by_offset[k - 1].offset) + " and " +
                     std::to_string(by_offset[k].offset) + " overlap");
}

std::uint64_t TetsReader::read_tag_names(std::uint64_t bytes, std::uint64_t checksum) {
    const std::uint64_t at = kFileHeaderBytes;
    if (bytes < 4 || bytes > file_bytes_ - std::min(file_bytes_, at + kTrailerBytes))
        fail("tag list", at, std::to_string(bytes) + " bytes, which do not fit the file");
    std::vector<unsigned char> block(bytes);
    read_at(at, block.data(), block.size(), "tag list");
    if (XXH3_64bits(block.data(), block.size()) != checksum)
        fail("tag list", at, "checksum mismatch: the tag list is damaged");
    const std::uint32_t count = get<std::uint32_t>(block.data());
    if (count > kMaxTagNames || count > (bytes - 4) / 12)
        fail("tag list", at, std::to_string(count) + " tags do not fit its bytes");
    std::uint64_t p = 4;
    header_.tag_names.resize(count);
    for (TagName& n : header_.tag_names) {
        if (bytes - p < 12) fail("tag list", at + p, "truncated");
        n.dimension = get<std::uint32_t>(block.data() + p);
        n.tag = get<std::uint32_t>(block.data() + p + 4);
        const std::uint32_t length = get<std::uint32_t>(block.data() + p + 8);
        p += 12;
        if (length > kMaxTagNameBytes || length > bytes - p)
            fail("tag list", at + p - 4, "a name runs past the list or is too long");
        n.name.assign(reinterpret_cast<const char*>(block.data() + p), length);
        p += length;
    }
    if (const std::string fault = tag_names_fault(header_.tag_names); !fault.empty()) fail("tag list", at, fault);
    if (header_.version_minor >= kTetsCellValuesVersionMinor) p = read_cell_names(block, p);
    if (p != bytes) fail("tag list", at + p, std::to_string(bytes - p) + " bytes are left after the last tag");
    return bytes;
}

std::uint64_t TetsReader::read_cell_names(const std::vector<unsigned char>& block, std::uint64_t p) {
    const std::uint64_t at = kFileHeaderBytes, bytes = block.size();
    if (bytes - p < 4) fail("tag list", at + p, "truncated before the cell value names (format 3.1)");
    const std::uint32_t count = get<std::uint32_t>(block.data() + p);
    if (count == 0 || count > std::uint32_t(kMaxCellValues))
        fail("tag list", at + p,
             std::to_string(count) + " cell values (format 3.1: 1 to " + std::to_string(kMaxCellValues) + ")");
    p += 4;
    header_.cell_names.resize(count);
    for (std::string& name : header_.cell_names) {
        if (bytes - p < 4) fail("tag list", at + p, "truncated inside the cell value names");
        const std::uint32_t length = get<std::uint32_t>(block.data() + p);
        p += 4;
        if (length > std::uint32_t(kMaxAttributeNameBytes) || length > bytes - p)
            fail("tag list", at + p - 4, "a cell value's name runs past the list or is too long");
        name.assign(reinterpret_cast<const char*>(block.data() + p), length);
        p += length;
    }
    if (const std::string fault = cell_names_fault(header_.cell_names); !fault.empty()) fail("tag list", at, fault);
    return p;
}

TetsReader::~TetsReader() = default;

void TetsReader::fail(const std::string& where, std::uint64_t offset, const std::string& what) const {
    format_fault(file_path_, where, offset, what);
}

void TetsReader::read_at(std::uint64_t offset, void* data, std::size_t n, const std::string& where) {
    if (offset > file_bytes_ || n > file_bytes_ - offset)
        fail(where, offset,
             "truncated: needs " + std::to_string(n) + " bytes, the file has " +
                 std::to_string(file_bytes_ - std::min(offset, file_bytes_)));
    if (fseeko(file_.get(), static_cast<off_t>(offset), SEEK_SET) != 0 || std::fread(data, 1, n, file_.get()) != n)
        throw IoError(file_path_ + ": read failed at byte " + std::to_string(offset) + ": " + std::strerror(errno));
}

std::size_t TetsReader::part_of(std::uint64_t k) const {
    if (k >= index_.size())
        throw std::out_of_range(path_ + ": chunk " + std::to_string(k) + " of " + std::to_string(index_.size()));
    const auto p = std::upper_bound(parts_.begin(), parts_.end(), k,
                                    [](std::uint64_t c, const TetsPart& part) { return c < part.first_chunk; });
    return static_cast<std::size_t>(p - parts_.begin()) - 1;
}

void TetsReader::read_chunk(std::uint64_t k, ChunkData& out) {
    read_chunk_bytes(k, buffer_);
    decode_chunk(k, buffer_, out);
}

void TetsReader::read_chunk_bytes(std::uint64_t k, std::vector<unsigned char>& bytes) {
    const std::size_t p = part_of(k);
    if (p != open_part_ || !file_) open_part(p);
    const ChunkEntry& e = index_[k];
    bytes.resize(e.bytes);  // bounded: the index entry was checked against the limits and the file size
    read_at(e.offset, bytes.data(), e.bytes, "chunk " + std::to_string(k - parts_[p].first_chunk));
}

void TetsReader::decode_chunk(std::uint64_t k, const std::vector<unsigned char>& bytes, ChunkData& out) const {
    const TetsPart& part = parts_[part_of(k)];
    const ChunkEntry& e = index_[k];
    const std::string where = "chunk " + std::to_string(k - part.first_chunk);
    const auto fail = [&](std::uint64_t offset, const std::string& what) { format_fault(part.path, where, offset, what); };
    if (bytes.size() != e.bytes) throw std::logic_error(path_ + ": decode_chunk given another chunk's bytes");
    const unsigned char* h = bytes.data();
    if (std::memcmp(h, kChunkMagic, 4) != 0) fail(e.offset, "bad chunk magic");
    if (get<std::uint32_t>(h + 4) != header_.attribute_count || get<std::uint64_t>(h + 8) != e.vertex_count ||
        get<std::uint64_t>(h + 16) != e.tet_count || get<std::uint64_t>(h + 24) != e.source_chunk ||
        get<std::uint64_t>(h + 32) != e.sequence || get<std::uint64_t>(h + 40) != e.bytes - kChunkHeaderBytes ||
        get<std::uint64_t>(h + 56) != e.checksum)
        fail(e.offset, "chunk header does not match the index");
    if (chunk_checksum(h, e.bytes - kChunkHeaderBytes) != e.checksum)
        fail(e.offset, "checksum mismatch: the chunk is corrupt");

    out.source_chunk = e.source_chunk;
    out.sequence = e.sequence;
    out.vertices.resize(e.vertex_count);
    out.tets.resize(e.tet_count);
    try {
        detail::decode_payload(part.version_major, header_.attribute_count, h + kChunkHeaderBytes,
                               e.bytes - kChunkHeaderBytes, out, static_cast<std::uint32_t>(header_.cell_names.size()));
    } catch (const detail::PayloadError& error) {
        fail(e.offset + kChunkHeaderBytes + error.offset, error.what);
    }
}

}  // namespace tetstream
