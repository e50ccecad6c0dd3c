// tetstream — the chunked tetrahedron file (.tets): writer and reader.
//
// docs/format.md is the specification; this header is its implementation.
// One format for inputs and outputs: a header, self-contained chunks (the
// tetrahedra of a chunk and the vertices they use, each vertex with its
// canonical key and level), a per-chunk XXH3 checksum, and an index plus a
// trailer at the end. A file without a valid trailer is incomplete.
//
// Contract:
// - TetsWriter writes through an AtomicOutputFile (atomic_file.h): a unique
//   temporary beside <path>, renamed to <path> only in finish(), so an
//   output appears under its final name only when complete. A writer
//   destroyed without finish() removes its temporary.
// - TetsReader validates the header, trailer and index when opened and each
//   chunk when read: sizes against the file length and sane limits before
//   any allocation, checksums, vertex indices in range, finite coordinates.
//   Any violation throws FormatError naming the file, the chunk, the byte
//   offset and what is wrong.
// - Chunks are listed in the index in canonical order, (source chunk,
//   sequence), whatever order they were written in; readers see that order.
//
// Thread safety: a TetsWriter may be shared by threads (append_chunk locks);
// a TetsReader is used by one thread at a time (it owns a file position).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "tetstream/core/error.h"
#include "tetstream/core/vertex.h"

namespace tetstream {

class AtomicOutputFile;

/// Malformed, truncated or incomplete file; the message names the file, the
/// chunk and the byte offset where known.
class FormatError : public Error {
public:
    using Error::Error;
};

/// Failure of the operating system to read or write (disk full, permission).
class IoError : public Error {
public:
    using Error::Error;
};

/// Writers write version 2.0, or 3.0 for a tagged file (TetsHeader::tagged:
/// 2.0 plus each chunk's origin table and the file's tag list), 3.1 for one
/// whose origins carry cell values; readers read 1.0, 2.0, 3.0 and 3.1
/// (docs/format.md).
inline constexpr std::uint32_t kTetsVersionMajor = 2;
inline constexpr std::uint32_t kTetsTaggedVersionMajor = 3;
inline constexpr std::uint32_t kTetsVersionMinor = 0;
inline constexpr std::uint32_t kTetsOldestVersionMajor = 1;
inline constexpr std::uint32_t kTetsNewestVersionMajor = kTetsTaggedVersionMajor;
inline constexpr int kMaxAttributeNameBytes = 31;
/// A tagged file with cell values (TetsHeader::cell_names) is version 3.1:
/// its tag list ends with their names and each origin entry holds them.
inline constexpr std::uint32_t kTetsCellValuesVersionMinor = 1;
/// Cell values an origin carries (the input's cell data, a vector as three).
inline constexpr int kMaxCellValues = 8;

/// Face code of a tetrahedron record: 4 bits per face (face i is opposite
/// vertex i); the value is the face of the origin tetrahedron the face lies
/// on (0..3), or kInteriorFace if it lies inside the origin.
inline constexpr std::uint16_t kInteriorFace = 0xF;
inline constexpr std::uint16_t kOwnFaces = 0x3210;  ///< a tetrahedron that is its own origin

/// What a file holds: an input mesh (made by gen or import; each tetrahedron
/// is its own origin) or the leaves of a refinement.
enum class TetsKind : std::uint32_t { mesh = 0, leaves = 1 };

/// A tag a tagged file uses: a region (dimension 3, on tetrahedra) or a
/// boundary (dimension 2, on faces), with its name where the input mesh
/// gave one (Gmsh's $PhysicalNames). Tag 0 means "none" and is never listed.
struct TagName {
    std::uint32_t dimension = 3;
    std::uint32_t tag = 0;
    std::string name;
    friend bool operator==(const TagName&, const TagName&) = default;
};
inline constexpr std::size_t kMaxTagNameBytes = 255;
inline constexpr std::size_t kMaxTagNames = std::size_t(1) << 20;

struct TetsHeader {
    TetsKind kind = TetsKind::mesh;
    std::uint32_t attribute_count = 0;  ///< doubles per vertex, <= kMaxVertexAttributes
    std::array<std::string, kMaxVertexAttributes> attribute_names{};
    std::string generator;  ///< free text: program, version, command (<= 191 bytes)
    /// As read. A writer writes version_major (kTetsVersionMajor, or 1 for
    /// tools that read only version 1.0's fixed records) and kTetsVersionMinor.
    std::uint32_t version_major = kTetsVersionMajor;
    std::uint32_t version_minor = kTetsVersionMinor;
    /// The chunks carry origin tables (ChunkData::origins): the file is
    /// written as version 3.0 whatever version_major asks for (but 1).
    bool tagged = false;
    /// Every region and boundary tag the file uses, by (dimension, tag);
    /// tagged files only.
    std::vector<TagName> tag_names;
    /// Tagged files: the names of the cell values every origin carries
    /// (OriginTags::cells), at most kMaxCellValues, each 1 to
    /// kMaxAttributeNameBytes bytes, distinct. Not empty: version 3.1.
    std::vector<std::string> cell_names;
};

/// A tetrahedron record: chunk-local vertex indices (positively oriented),
/// the index of the tetrahedron it came from within its source chunk, and
/// which faces of that origin tetrahedron its faces lie on.
struct TetRecord {
    std::array<std::uint32_t, 4> v;
    std::uint32_t origin;
    std::uint16_t faces;
};

/// What a tagged file records of an origin (a tetrahedron of the source
/// chunk): the input mesh element every leaf of it descends from, its
/// region, and the boundary tag of each of its faces. A leaf inherits them
/// (inherited_tags): a leaf's face that lies on a face of its origin has
/// that face's tag, so refinement keeps regions, boundaries and the
/// element each leaf came from, however often it is repeated.
struct OriginTags {
    std::uint32_t origin = 0;              ///< as TetRecord::origin
    std::uint32_t region = 0;              ///< 0: none
    std::uint64_t element = 0;             ///< the input mesh's number of the element (import: the file's own)
    std::array<std::uint32_t, 4> faces{};  ///< face g of the origin (opposite corner g): its tag, 0 none
    /// Bit g: face g is tagged and shared with a second input tetrahedron
    /// (an interior surface), so that exports write it from one side only.
    std::uint8_t twins = 0;
    /// The input cell's data: value i is named TetsHeader::cell_names[i];
    /// finite; the values past the names' count are 0.
    std::array<double, kMaxCellValues> cells{};
    friend bool operator==(const OriginTags&, const OriginTags&) = default;
};

/// One chunk in memory: plain data, reused between reads.
struct ChunkData {
    std::uint64_t source_chunk = 0;  ///< chunk of the input it was refined from (own index for a mesh)
    std::uint64_t sequence = 0;      ///< piece number within the source chunk
    std::vector<Vertex> vertices;    ///< position, key, level, attributes (input_faces is 0)
    std::vector<TetRecord> tets;
    /// Tagged files: one entry per origin its records use, by increasing
    /// origin; empty otherwise.
    std::vector<OriginTags> origins;
    void clear() {
        vertices.clear();
        tets.clear();
        origins.clear();
    }
};

/// The entry of `origin` in a tagged chunk's table, or null.
inline const OriginTags* find_origin(const ChunkData& chunk, std::uint32_t origin) {
    auto it = std::lower_bound(chunk.origins.begin(), chunk.origins.end(), origin,
                               [](const OriginTags& o, std::uint32_t x) { return o.origin < x; });
    return it != chunk.origins.end() && it->origin == origin ? &*it : nullptr;
}

/// The tags of a tetrahedron whose faces lie on `faces` (TetRecord::faces)
/// of an origin tagged `o`: its region and element, and for each face f
/// the tag of the origin's face it lies on (0 inside the origin). A
/// refinement records these as the origin entry of the leaves it makes.
inline OriginTags inherited_tags(const OriginTags& o, std::uint16_t faces, std::uint32_t as_origin) {
    OriginTags t;
    t.origin = as_origin;
    t.region = o.region;
    t.element = o.element;
    t.cells = o.cells;
    for (int f = 0; f < 4; ++f) {
        const unsigned code = faces >> (4 * f) & 0xFu;
        if (code > 3) continue;
        t.faces[f] = o.faces[code];
        if (o.twins >> code & 1u) t.twins = static_cast<std::uint8_t>(t.twins | 1u << f);
    }
    return t;
}

/// The tags of tetrahedron t of a tagged chunk, as the origin of the
/// leaves a refinement makes of it (numbered t in this chunk).
inline OriginTags tags_of(const ChunkData& chunk, std::size_t t) {
    const TetRecord& r = chunk.tets[t];
    const OriginTags* o = find_origin(chunk, r.origin);  // present: readers and writers check every record's
    return o ? inherited_tags(*o, r.faces, static_cast<std::uint32_t>(t)) : OriginTags{static_cast<std::uint32_t>(t)};
}

/// Index entry of one chunk.
struct ChunkEntry {
    std::uint64_t offset = 0;  ///< of the chunk header, from the start of the file
    std::uint64_t bytes = 0;   ///< header + payload
    std::uint64_t vertex_count = 0;
    std::uint64_t tet_count = 0;
    std::uint64_t source_chunk = 0;
    std::uint64_t sequence = 0;
    std::uint64_t checksum = 0;  ///< XXH3-64 of the chunk header (checksum field 0) and payload
};

/// Totals stored in the trailer.
struct TetsSummary {
    std::uint64_t chunk_count = 0;
    std::uint64_t tet_count = 0;
    std::uint64_t vertex_records = 0;      ///< sum over chunks (shared vertices counted per chunk)
    std::uint64_t source_chunk_count = 0;  ///< chunks of the file this one was refined from (0: none)
    std::array<double, 3> bbox_min{0, 0, 0}, bbox_max{0, 0, 0};
    double volume = 0.0;       ///< sum of tetrahedron volumes (compensated)
    std::uint64_t digest = 0;  ///< content digest, see content_digest()
};

/// Bytes of a version 1.0 vertex record with `attributes` attributes (a
/// version 2.0 chunk takes about half; PieceBuilder bounds a piece by these).
constexpr std::uint64_t vertex_record_bytes(std::uint32_t attributes) {
    return 48 + 8 * std::uint64_t(attributes);
}
inline constexpr std::uint64_t kTetRecordBytes = 24;
inline constexpr std::uint64_t kChunkHeaderBytes = 64;
inline constexpr std::uint64_t kFileHeaderBytes = 512;
inline constexpr std::uint64_t kIndexEntryBytes = 56;
inline constexpr std::uint64_t kTrailerBytes = 160;
/// Sane limits checked before any allocation.
inline constexpr std::uint64_t kMaxChunkTets = std::uint64_t(1) << 28;
inline constexpr std::uint64_t kMaxChunkVertices = std::uint64_t(1) << 30;

/// Contribution of one chunk to the content digest. The digest of a file is
/// the sum (mod 2^64) over its chunks, so it depends on the content in
/// canonical order only, not on the order chunks were written in, and the
/// digests of files holding disjoint chunk ranges add up to the digest of
/// the whole (docs/format.md).
std::uint64_t chunk_digest(std::uint64_t source_chunk, std::uint64_t sequence, std::uint64_t checksum);

class TetsWriter {
public:
    /// Creates the temporary beside `path` and writes the header. Throws IoError.
    TetsWriter(std::string path, const TetsHeader& header);
    ~TetsWriter();
    TetsWriter(const TetsWriter&) = delete;
    TetsWriter& operator=(const TetsWriter&) = delete;

    /// Appends a chunk (any order; the index sorts them). Validates that
    /// vertex indices are in range and the attribute count matches. Thread
    /// safe. Returns its index entry.
    ChunkEntry append_chunk(const ChunkData& chunk);

    /// Appends a chunk read from another file (TetsReader::chunk_bytes, the
    /// same attribute count and version) as it is, without encoding it
    /// again; `chunk` is its decoded content (for the box and the volume).
    ChunkEntry append_encoded_chunk(const ChunkData& chunk, const std::vector<unsigned char>& bytes);

    /// Writes the index and trailer, flushes, renames to the final path.
    /// `source_chunk_count` is recorded for refined files.
    TetsSummary finish(std::uint64_t source_chunk_count = 0);

    const std::string& path() const { return path_; }
    std::uint64_t bytes_written() const;

private:
    /// An encoding buffer, uninitialised.
    struct Buffer {
        std::unique_ptr<unsigned char[]> data;
        std::size_t capacity = 0;
    };
    Buffer take_buffer(std::size_t bytes);
    ChunkEntry write_chunk(const ChunkData& chunk, const unsigned char* bytes, std::size_t n, std::uint64_t checksum);
    void write_bytes(const void* data, std::size_t n);
    std::string path_;
    TetsHeader header_;
    std::unique_ptr<AtomicOutputFile> file_;
    mutable std::mutex mutex_;
    std::uint64_t offset_ = 0;
    std::vector<ChunkEntry> index_;
    std::vector<std::tuple<std::uint64_t, std::uint64_t, double>> chunk_volumes_;  ///< (source, sequence, volume)
    TetsSummary summary_;
    bool finished_ = false;
    /// Encoding buffers given back after their write, one for each thread
    /// that appends at once: a fresh one for every chunk (megabytes) would
    /// be new pages, zeroed by the kernel and faulted in under the lock of
    /// the process's address space that every appending thread shares.
    std::vector<Buffer> spare_buffers_;
};

/// A file a reader reads: the file itself, or one part of a dataset.
struct TetsPart {
    std::string path;
    std::uint64_t bytes = 0;
    std::uint64_t first_chunk = 0, chunk_count = 0;  ///< its chunks, in the reader's index
    std::uint32_t version_major = kTetsVersionMajor;
};

/// A digest, a checksum or an id as reports, manifests and `info` write
/// it: 16 lowercase hexadecimal digits.
std::string hex_digest(std::uint64_t v);

class TetsReader {
public:
    /// Opens and validates header, trailer and index. Throws FormatError (or
    /// IoError if the file cannot be opened). A directory is read as a
    /// dataset (dataset.h): its parts, in unit order, as one file, after
    /// checking that each belongs to its unit and none is missing (the
    /// summary's volume is the parts' volumes summed, which may differ from
    /// a single file's in the last bits; counts and digest are exact).
    explicit TetsReader(std::string path);
    ~TetsReader();
    TetsReader(const TetsReader&) = delete;
    TetsReader& operator=(const TetsReader&) = delete;

    const std::string& path() const { return path_; }
    const TetsHeader& header() const { return header_; }
    const TetsSummary& summary() const { return summary_; }
    const std::vector<ChunkEntry>& index() const { return index_; }
    std::uint64_t chunk_count() const { return index_.size(); }
    /// The files read: one, or a dataset's parts.
    const std::vector<TetsPart>& parts() const { return parts_; }
    bool is_dataset() const { return dataset_; }

    /// Reads and validates chunk k (index order) into `out`.
    void read_chunk(std::uint64_t k, ChunkData& out);
    /// The two halves of read_chunk, for a pipeline (chunk_pipeline.h):
    /// read_chunk_bytes reads chunk k's encoded bytes (header and payload)
    /// as they are on disk; decode_chunk checks them against the index and
    /// their checksum and decodes them. Thread safety: read_chunk and
    /// read_chunk_bytes one thread at a time; decode_chunk is const and
    /// may run on any number of threads at once, beside them.
    void read_chunk_bytes(std::uint64_t k, std::vector<unsigned char>& bytes);
    void decode_chunk(std::uint64_t k, const std::vector<unsigned char>& bytes, ChunkData& out) const;
    /// The encoded bytes (chunk header and payload) of the chunk read last,
    /// checksum verified: a merge copies them without encoding again.
    const std::vector<unsigned char>& chunk_bytes() const { return buffer_; }

private:
    void open_file();
    void open_dataset();
    void open_part(std::size_t p);
    std::uint64_t read_tag_names(std::uint64_t bytes, std::uint64_t checksum);  ///< its bytes
    /// 3.1's cell value names, from byte p of the tag list; returns the end.
    std::uint64_t read_cell_names(const std::vector<unsigned char>& block, std::uint64_t p);
    std::size_t part_of(std::uint64_t k) const;
    [[noreturn]] void fail(const std::string& where, std::uint64_t offset, const std::string& what) const;
    void read_at(std::uint64_t offset, void* data, std::size_t n, const std::string& where);
    std::string path_;
    std::string file_path_;  ///< of the file open: path_, or a part's
    std::vector<TetsPart> parts_;
    std::size_t open_part_ = 0;
    bool dataset_ = false;
    struct CloseFile {
        void operator()(std::FILE* f) const { std::fclose(f); }
    };
    std::unique_ptr<std::FILE, CloseFile> file_;  // closed on every exit, a constructor's throw included
    std::uint64_t file_bytes_ = 0;
    TetsHeader header_;
    TetsSummary summary_;
    std::vector<ChunkEntry> index_;
    std::vector<unsigned char> buffer_;
};

}  // namespace tetstream
