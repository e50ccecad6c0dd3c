// tetstream import in bounded memory: a binary Gmsh MSH 4.1 file larger than
// memory into the .tets file the in-memory import (import_mesh.cpp) makes of
// it, byte for byte where the file's node tags ascend through it (Gmsh's).
//
// The file is read once, in order. Node coordinates, and each $NodeData
// section's values, go to scratch arrays by node tag; the $ElementData
// element map to one by element tag; tetrahedra and tagged triangles to
// scratch files. Every tetrahedron's corners are then fetched through a
// bounded cache of node blocks (Gmsh's node order is spatially coherent),
// checked and oriented by the in-memory import's rule, and keyed by its
// centroid on the Hilbert curve. Boundary tags come from a sort-merge join
// of the tagged triangles with the tetrahedra's faces, both sorted by their
// corners; the tetrahedra, with their tags, are sorted by key externally
// (external_sort.h) and cut into chunks, whose vertices come through the
// caches again. Memory: the budget (the sorts and the caches), two bits a
// node (which nodes are defined, then which are used, and their ranks),
// and one chunk.
#include <fcntl.h>
#include <sys/stat.h>
#include <algorithm>

#include <unistd.h>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <tuple>

#include "file_extension.h"
#include "import_rules.h"
#include "spool.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/printable.h"
#include "tetstream/core/topology.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/external_sort.h"
#include "tetstream/stream/mesh_chunker.h"
#include "tetstream/stream/mesh_jobs.h"

namespace tetstream {
namespace {

namespace fs = std::filesystem;

/// A file read in order through a buffer, knowing the byte it is at for
/// messages.
class StreamReader {
public:
    explicit StreamReader(const std::string& path) : path_(path), buffer_(1 << 20) {
        file_ = std::fopen(path.c_str(), "rb");
        if (!file_) throw IoError(path + ": cannot open: " + std::strerror(errno));
        struct stat st {};
        if (::fstat(::fileno(file_), &st) == 0) size_on_disk_ = static_cast<std::uint64_t>(st.st_size);
    }
    ~StreamReader() { std::fclose(file_); }
    StreamReader(const StreamReader&) = delete;
    StreamReader& operator=(const StreamReader&) = delete;

    const std::string& path() const { return path_; }
    std::uint64_t offset() const { return base_ + at_; }
    /// Items of `bytes` each that what is left of the file could hold.
    std::uint64_t room(std::uint64_t bytes) const {
        return (size_on_disk_ - std::min(size_on_disk_, offset())) / std::max<std::uint64_t>(bytes, 1);
    }
    /// Fails unless `count` items of `bytes` each fit in what is left of
    /// the file: a damaged count is named, never allocated or skipped.
    void require_room(std::uint64_t count, std::uint64_t bytes, const std::string& what) const {
        if (count > room(bytes)) fail(what + " of " + std::to_string(count) + " exceeds the file");
    }
    [[noreturn]] void fail(const std::string& what) const { fail_at(offset(), what); }
    [[noreturn]] void fail_at(std::uint64_t byte, const std::string& what) const {
        throw FormatError(path_ + ": byte " + std::to_string(byte) + ": " + printable(what));
    }

    void read(void* out, std::size_t n, const char* what) {
        auto* p = static_cast<char*>(out);
        while (n) {
            if (at_ == size_ && !fill()) fail(std::string("the file ends reading ") + what);
            const std::size_t k = std::min(n, size_ - at_);
            std::memcpy(p, buffer_.data() + at_, k);
            at_ += k, p += k, n -= k;
        }
    }
    template <class T>
    T binary(const char* what) {
        T v;
        read(&v, sizeof v, what);
        return v;
    }
    void skip(std::uint64_t n, const char* what) {
        while (n) {
            if (at_ == size_ && !fill()) fail(std::string("the file ends inside ") + what);
            const std::size_t k = static_cast<std::size_t>(std::min<std::uint64_t>(n, size_ - at_));
            at_ += k, n -= k;
        }
    }
    /// The next line that is not blank, without its end (at most 200 bytes:
    /// a section's name or an ASCII header); empty at the file's end.
    std::string line() {
        std::string s;
        while (true) {
            if (at_ == size_ && !fill()) return s;
            const char c = buffer_[at_++];
            if (c == '\n') {
                while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back())))
                    s.pop_back();
                if (!s.empty()) return s;
                continue;
            }
            if (s.empty() && std::isspace(static_cast<unsigned char>(c))) continue;
            if (s.size() == 200) fail("expected a line of at most 200 bytes");
            s += c;
        }
    }
    /// The bytes up to the line `end` (consumed, not returned); at most
    /// `limit` of them kept (0: none, the section skipped).
    std::string until_line(const std::string& end, std::size_t limit) {
        const std::string mark = "\n" + end;
        std::string kept;
        std::size_t matched = 1;  // the section's name line ended with a '\n'
        while (true) {
            if (at_ == size_ && !fill()) fail("missing '" + end + "'");
            const char c = buffer_[at_++];
            if (limit) {
                if (kept.size() == limit)
                    fail("a section of more than " + std::to_string(limit) + " bytes before '" + end + "'");
                kept += c;
            }
            matched = c == mark[matched] ? matched + 1 : c == '\n' ? 1 : 0;
            if (matched == mark.size()) {
                if (limit) kept.resize(kept.size() - end.size());
                return kept;
            }
        }
    }

private:
    bool fill() {
        base_ += size_;
        at_ = 0;
        size_ = std::fread(buffer_.data(), 1, buffer_.size(), file_);
        if (size_ == 0 && std::ferror(file_)) throw IoError(path_ + ": read failed: " + std::strerror(errno));
        return size_ > 0;
    }

    std::string path_;
    std::FILE* file_ = nullptr;
    std::vector<char> buffer_;
    std::size_t at_ = 0, size_ = 0;
    std::uint64_t base_ = 0, size_on_disk_ = 0;
};

/// Reads fixed-size values of a file from a byte on, by pread through a
/// buffer of its own: the node tags of a block, read beside the block's
/// coordinates that follow them.
class ValueCursor {
public:
    ValueCursor(const std::string& path, std::uint64_t offset) : path_(path), offset_(offset), buffer_(1 << 16) {
        fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd_ < 0) throw IoError(path + ": cannot open: " + std::strerror(errno));
    }
    ~ValueCursor() { ::close(fd_); }
    ValueCursor(const ValueCursor&) = delete;
    ValueCursor& operator=(const ValueCursor&) = delete;
    std::uint64_t next() {
        if (at_ == count_) {
            const ::ssize_t got = ::pread(fd_, buffer_.data(), buffer_.size() * 8, static_cast<::off_t>(offset_));
            if (got < 8) throw IoError(path_ + ": read failed at byte " + std::to_string(offset_));
            count_ = static_cast<std::size_t>(got) / 8;
            offset_ += count_ * 8;
            at_ = 0;
        }
        return buffer_[at_++];
    }

private:
    std::string path_;
    int fd_ = -1;
    std::uint64_t offset_;
    std::vector<std::uint64_t> buffer_;
    std::size_t at_ = 0, count_ = 0;
};

/// Records of T by index on disk (a scratch file, sparse where nothing was
/// written: zeros), read through a direct-mapped cache of blocks of 2048:
/// the nodes' coordinates, their point data, the element map.
template <class T>
class ScratchArray {
public:
    ScratchArray(const std::string& directory, std::string label, std::uint64_t count)
        : scratch_(directory, std::move(label)), count_(count) {
        if (::ftruncate(::fileno(scratch_.stream()), static_cast<::off_t>(count * sizeof(T))) != 0)
            throw IoError(scratch_.label() + ": cannot size a scratch file (disk full?): " + std::strerror(errno));
    }
    /// The cache: blocks within `memory` bytes (at least four), allocated
    /// as they are first read.
    void set_cache(std::size_t memory) { slots_.resize(std::max<std::size_t>(4, memory / (kBlock * sizeof(T)))); }
    /// Writes records [first, first + n) (any order of calls, before any read).
    void write(std::uint64_t first, const T* x, std::size_t n) {
        scratch_.write_at(x, n * sizeof(T), first * sizeof(T));
    }
    /// Record i, valid until the next call (which may evict its block).
    const T& at(std::uint64_t i) {
        if (slots_.empty()) set_cache(0);
        const std::uint64_t block = i / kBlock;
        Slot& s = slots_[block % slots_.size()];
        if (s.block != block) {
            const std::uint64_t first = block * kBlock;
            const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(kBlock, count_ - first));
            s.records.resize(n);
            scratch_.read_at(s.records.data(), n * sizeof(T), first * sizeof(T));
            s.block = block;
        }
        return s.records[i % kBlock];
    }

private:
    static constexpr std::size_t kBlock = 2048;
    struct Slot {
        std::uint64_t block = ~std::uint64_t(0);
        std::vector<T> records;
    };
    ScratchFile scratch_;
    std::uint64_t count_;
    std::vector<Slot> slots_;
};

/// Records given by index, written to a ScratchArray a run of consecutive
/// indices at a time (flush() after the last).
template <class T>
class RunWriter {
public:
    explicit RunWriter(ScratchArray<T>& array) : array_(array) {}
    void put(std::uint64_t index, const T& record) {
        if (!run_.empty() && (index != first_ + run_.size() || run_.size() == 8192)) flush();
        if (run_.empty()) first_ = index;
        run_.push_back(record);
    }
    void flush() {
        if (!run_.empty()) array_.write(first_, run_.data(), run_.size());
        run_.clear();
    }

private:
    ScratchArray<T>& array_;
    std::vector<T> run_;
    std::uint64_t first_ = 0;
};

/// One bit a node, then each set bit's rank: which nodes are defined, then
/// which the tetrahedra use and their numbers (used nodes in node order, as
/// the in-memory import numbers them).
class NodeBits {
public:
    explicit NodeBits(std::uint64_t count) : words_((count + 63) / 64, 0) {}
    /// Sets bit i; false if it was set.
    bool set(std::uint64_t i) {
        const std::uint64_t bit = std::uint64_t(1) << (i % 64);
        const bool was = words_[i / 64] & bit;
        words_[i / 64] |= bit;
        return !was;
    }
    void clear() { std::fill(words_.begin(), words_.end(), 0); }
    /// Ranks from here on: call once every bit is set.
    std::uint64_t rank_all() {
        ranks_.resize(words_.size() / 8 + 1);
        std::uint64_t n = 0;
        for (std::size_t w = 0; w < words_.size(); ++w) {
            if (w % 8 == 0) ranks_[w / 8] = n;
            n += static_cast<std::uint64_t>(__builtin_popcountll(words_[w]));
        }
        return n;
    }
    /// Set bits below i.
    std::uint64_t rank(std::uint64_t i) const {
        const std::size_t w = static_cast<std::size_t>(i / 64);
        std::uint64_t n = ranks_[w / 8];
        for (std::size_t k = w / 8 * 8; k < w; ++k)
            n += static_cast<std::uint64_t>(__builtin_popcountll(words_[k]));
        return n + static_cast<std::uint64_t>(__builtin_popcountll(words_[w] & ((std::uint64_t(1) << (i % 64)) - 1)));
    }

private:
    std::vector<std::uint64_t> words_, ranks_;
};

// The records the passes write and sort.
struct FileTet {  // as the file gives it: node indices, its element and region
    std::array<std::uint64_t, 4> corners;
    std::uint64_t element;
    std::uint32_t region;
};
struct KeyedTet {  // oriented, with its place on the curve
    std::uint64_t key;
    std::array<std::uint64_t, 4> corners;
    std::uint64_t element;
    std::uint32_t region;
};
struct Corners3 {  // a triangle's or face's nodes, ascending
    std::array<std::uint64_t, 3> v;
};
struct TriangleRecord {
    Corners3 nodes;
    std::uint64_t index, element;
    std::uint32_t tag;
};
struct FaceRecord {
    Corners3 nodes;
    std::uint64_t tet;
    std::uint32_t face;
};
struct FaceTag {
    std::uint64_t tet;
    std::uint32_t face, tag;
    std::uint32_t twin;
};
struct SortedTet {  // what a chunk is cut from
    std::uint64_t key, index;
    std::array<std::uint64_t, 4> corners;
    OriginTags tags;
};

struct TriangleOrder {
    bool operator()(const TriangleRecord& a, const TriangleRecord& b) const {
        return std::tie(a.nodes.v, a.index) < std::tie(b.nodes.v, b.index);
    }
};
struct FaceOrder {
    bool operator()(const FaceRecord& a, const FaceRecord& b) const {
        return std::tie(a.nodes.v, a.tet, a.face) < std::tie(b.nodes.v, b.tet, b.face);
    }
};
struct FaceTagOrder {
    bool operator()(const FaceTag& a, const FaceTag& b) const {
        return std::tie(a.tet, a.face) < std::tie(b.tet, b.face);
    }
};
struct CurveOrder {
    bool operator()(const SortedTet& a, const SortedTet& b) const {
        return std::tie(a.key, a.index) < std::tie(b.key, b.index);
    }
};

Corners3 ascending(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
    Corners3 t{{a, b, c}};
    std::sort(t.v.begin(), t.v.end());
    return t;
}

/// What the file gives, read in one pass.
struct ReadMesh {
    std::uint64_t nodes = 0, first_tag = 0, tets = 0, triangles = 0;
    std::uint64_t elements = 0, least_element = 0, largest_element = 0;  // the $Elements section's header
    Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    detail::TagNames names;
    std::map<std::string, std::uint64_t> other, high_order;
    std::vector<std::string> field_names, dropped_fields;
};

/// A $NodeData section kept: its values by node, and where they go among a
/// vertex's attributes (the level where `level`).
struct PointData {
    bool level = false;
    std::size_t first = 0;  // attribute
    int components = 1;
    std::unique_ptr<ScratchArray<std::array<double, 3>>> values;
};

class BoundedImport {
public:
    explicit BoundedImport(const ImportOptions& o)
        : o_(o),
          directory_(scratch_directory(o.output)),
          share_(std::max<std::size_t>(o.memory_bytes / 6, 1 << 16)),
          tets_(directory_, o.input + " (tetrahedra)"),
          triangles_(std::make_unique<ExternalSorter<TriangleRecord, TriangleOrder>>(
              directory_, o.input + " (triangles)", share_)) {}

    ImportReport run();

private:
    static std::string scratch_directory(const std::string& output) {
        const fs::path dir = fs::path(output).parent_path();
        return dir.empty() ? "." : dir.string();
    }
    void read_file();
    void read_header(StreamReader& in);
    void read_nodes(StreamReader& in);
    void read_elements(StreamReader& in, const detail::EntityPhysicals& physicals);
    detail::GmshDataHeader read_data_header(StreamReader& in, const std::string& kind);
    void read_node_data(StreamReader& in);
    void read_element_data(StreamReader& in);
    std::uint64_t input_element(std::uint64_t element);
    Vertex input_vertex(std::uint64_t node);
    void orient_and_key(detail::Spool& keyed, ExternalSorter<FaceRecord, FaceOrder>* faces, ImportReport& report);
    void orient_and_tag(detail::Spool& keyed, ExternalSorter<FaceTag, FaceTagOrder>& face_tags, ImportReport& report);
    void sort_along_curve(detail::Spool& keyed, ExternalSorter<FaceTag, FaceTagOrder>& face_tags,
                          ExternalSorter<SortedTet, CurveOrder>& sorted, std::set<std::uint32_t>& regions,
                          std::set<std::uint32_t>& boundaries);
    TetsHeader header(const std::set<std::uint32_t>& regions, const std::set<std::uint32_t>& boundaries,
                      ImportReport& report) const;
    void join_faces(ExternalSorter<FaceRecord, FaceOrder>& faces, ExternalSorter<FaceTag, FaceTagOrder>& tags,
                    ImportReport& report);
    void write_chunks(ExternalSorter<SortedTet, CurveOrder>& sorted, const TetsHeader& header, ImportReport& report);

    const ImportOptions& o_;
    std::string directory_;
    // The budget: half for the node cache, whose reads are random; a sixth
    // for each sort, whose reads are in order (three at most hold memory at
    // once: the triangles' and the faces' merges and the face tags').
    std::size_t share_;
    ReadMesh mesh_;
    std::unique_ptr<ScratchArray<Vec3>> store_;
    std::vector<PointData> point_data_;
    std::unique_ptr<ScratchArray<std::uint64_t>> element_of_;  // by element tag: 1 + the element named, 0 none
    std::unique_ptr<NodeBits> bits_;
    detail::Spool tets_;
    std::unique_ptr<ExternalSorter<TriangleRecord, TriangleOrder>> triangles_;
};

void BoundedImport::read_header(StreamReader& in) {
    if (in.line() != "$MeshFormat") in.fail("expected '$MeshFormat'");
    const std::uint64_t at = in.offset();
    const std::string format = in.line();
    if (format != "4.1 1 8")
        in.fail_at(at, "'" + format.substr(0, 40) +
                           "': an import in bounded memory reads binary MSH 4.1 files "
                           "('4.1 1 8'; import without a memory bound reads the others)");
    if (in.binary<std::int32_t>("the endianness check") != 1) in.fail("a binary file of the other endianness");
    if (in.line() != "$EndMeshFormat") in.fail("expected '$EndMeshFormat'");
}

void BoundedImport::read_nodes(StreamReader& in) {
    const auto blocks = in.binary<std::uint64_t>("the node block count");
    const auto count = in.binary<std::uint64_t>("the node count");
    const auto min_tag = in.binary<std::uint64_t>("the least node tag");
    const auto max_tag = in.binary<std::uint64_t>("the largest node tag");
    if (count && (max_tag < min_tag || max_tag - min_tag != count - 1))
        in.fail("node tags " + std::to_string(min_tag) + " to " + std::to_string(max_tag) + " for " +
                std::to_string(count) +
                " nodes: an import in bounded memory needs consecutive node tags (Gmsh's "
                "own numbering; import without a memory bound takes any)");
    in.require_room(count, 32, "a node count");
    mesh_.nodes = count;
    mesh_.first_tag = min_tag;
    store_ = std::make_unique<ScratchArray<Vec3>>(directory_, o_.input + " (nodes)", count);
    store_->set_cache(3 * share_);
    bits_ = std::make_unique<NodeBits>(count);
    RunWriter<Vec3> writer(*store_);
    std::uint64_t seen = 0;
    for (std::uint64_t b = 0; b < blocks; ++b) {
        const int dim = in.binary<std::int32_t>("an entity dimension");
        in.binary<std::int32_t>("an entity tag");
        const int parametric = in.binary<std::int32_t>("the parametric flag");
        const auto n = in.binary<std::uint64_t>("the nodes in a block");
        if (n > count - seen) in.fail("a node block of " + std::to_string(n) + " nodes, beyond the node count");
        ValueCursor tags(in.path(), in.offset());
        in.skip(n * 8, "a node block's tags");
        const int extra = parametric ? std::max(0, std::min(dim, 3)) : 0;
        for (std::uint64_t i = 0; i < n; ++i) {
            const std::uint64_t at = in.offset();
            const std::uint64_t tag = tags.next();
            Vec3 x;
            in.read(x.data(), sizeof x, "a coordinate");
            in.skip(std::uint64_t(extra) * 8, "a node's parameters");
            if (tag < min_tag || tag > max_tag)
                in.fail_at(at, "node " + std::to_string(tag) + " is outside the section's tags " +
                                   std::to_string(min_tag) + " to " + std::to_string(max_tag));
            const std::uint64_t index = tag - min_tag;
            if (!bits_->set(index)) in.fail_at(at, "node tag " + std::to_string(tag) + " appears twice");
            for (int a = 0; a < 3; ++a) {
                if (!is_coordinate_in_range(x[a]))
                    in.fail_at(at, "node " + std::to_string(tag) + " has coordinate " + std::to_string(x[a]) +
                                       ", beyond the coordinates tetstream takes (rescale the mesh)");
                mesh_.lo[a] = std::min(mesh_.lo[a], x[a]);
                mesh_.hi[a] = std::max(mesh_.hi[a], x[a]);
            }
            writer.put(index, x);
        }
        seen += n;
    }
    writer.flush();
    if (seen != count)
        in.fail("the node blocks hold " + std::to_string(seen) + " nodes, the section says " + std::to_string(count));
    bits_->clear();  // from here on: which nodes the tetrahedra use
}

void BoundedImport::read_elements(StreamReader& in, const detail::EntityPhysicals& physicals) {
    const auto blocks = in.binary<std::uint64_t>("the element block count");
    mesh_.elements = in.binary<std::uint64_t>("the element count");
    mesh_.least_element = in.binary<std::uint64_t>("the least element tag");
    mesh_.largest_element = in.binary<std::uint64_t>("the largest element tag");
    for (std::uint64_t b = 0; b < blocks; ++b) {
        const int dim = in.binary<std::int32_t>("an entity dimension");
        const int entity = in.binary<std::int32_t>("an entity tag");
        const int type = in.binary<std::int32_t>("an element type");
        const auto n = in.binary<std::uint64_t>("the elements in a block");
        const auto physical = physicals.find({dim, entity});
        const std::uint32_t region = physical == physicals.end() ? 0 : physical->second;
        const int per = detail::gmsh_nodes(type);
        if (per < 0) in.fail("unknown element type " + std::to_string(type));
        in.require_room(n, std::uint64_t(per + 1) * 8, "an element block");
        if (!detail::gmsh_kept(type, region)) {
            mesh_.other[detail::gmsh_kind(type)] += n;
            in.skip(n * std::uint64_t(per + 1) * 8, "an element block");
            continue;
        }
        if (type != 4 && type != 2) mesh_.high_order[detail::gmsh_kind(type)] += n;
        const bool tet = detail::gmsh_corners(type) == 4;
        std::vector<std::uint64_t> nodes(static_cast<std::size_t>(per) + 1);
        for (std::uint64_t e = 0; e < n; ++e) {
            const std::uint64_t at = in.offset();
            in.read(nodes.data(), nodes.size() * 8, "an element");
            const std::uint64_t element = nodes[0];
            for (int k = 1; k <= (tet ? 4 : 3); ++k) {
                if (nodes[k] < mesh_.first_tag || nodes[k] - mesh_.first_tag >= mesh_.nodes)
                    in.fail_at(at, "element " + std::to_string(element) + " refers to node " +
                                       std::to_string(nodes[k]) + ", which is not defined");
                nodes[k] -= mesh_.first_tag;
            }
            if (tet) {
                tets_.put(FileTet{{nodes[1], nodes[2], nodes[3], nodes[4]}, element, region});
                ++mesh_.tets;
            } else {
                triangles_->push({ascending(nodes[1], nodes[2], nodes[3]), mesh_.triangles++, element, region});
            }
        }
    }
}

/// The ASCII header of a data section, its lines gathered for the
/// in-memory import's parser (string, real and integer tags, each list
/// after its count).
detail::GmshDataHeader BoundedImport::read_data_header(StreamReader& in, const std::string& kind) {
    const std::uint64_t at = in.offset();
    std::string text = "\n";
    for (int list = 0; list < 3; ++list) {
        const std::string count = in.line();
        text += count + "\n";
        const long n = std::strtol(count.c_str(), nullptr, 10);
        if (n < 0 || n > 16) in.fail(kind + ": a tag count of " + count.substr(0, 20) + " (0 to 16)");
        for (long i = 0; i < n; ++i)
            text += in.line() + "\n";
    }
    return detail::read_gmsh_data_header(o_.input, std::move(text), at - 1, kind, in.room(12));
}

/// A $NodeData section: `level` the nodes' levels, another name a field of
/// 1 or 3 components, a name already read (a later time step) skipped, as
/// the in-memory import reads it.
void BoundedImport::read_node_data(StreamReader& in) {
    const detail::GmshDataHeader h = read_data_header(in, "$NodeData");
    const std::string section = "$NodeData '" + h.name + "'";
    const auto& names = mesh_.field_names;
    bool seen = std::find(names.begin(), names.end(), h.name) != names.end() ||
                std::find(names.begin(), names.end(), h.name + ".x") != names.end();
    for (const PointData& d : point_data_)
        seen = seen || (d.level && h.name == "level");
    const bool is_level = h.name == "level" && h.components == 1;
    const std::size_t first = mesh_.field_names.size();
    const bool kept =
        !seen && (is_level || detail::claim_field(mesh_.field_names, mesh_.dropped_fields, h.name, h.components));
    const std::uint64_t record = 4 + 8 * std::uint64_t(h.components);
    in.require_room(h.count, record, section);
    if (!kept) {
        in.skip(h.count * record, section.c_str());
        return;
    }
    PointData d{
        is_level, first, h.components,
        std::make_unique<ScratchArray<std::array<double, 3>>>(directory_, o_.input + " (point data)", mesh_.nodes)};
    RunWriter<std::array<double, 3>> writer(*d.values);
    for (std::uint64_t i = 0; i < h.count; ++i) {
        const std::uint64_t at = in.offset();
        const auto tag = static_cast<std::uint64_t>(in.binary<std::int32_t>("a node tag"));
        std::array<double, 3> v{};
        in.read(v.data(), 8 * std::size_t(h.components), "a value");
        if (tag < mesh_.first_tag || tag - mesh_.first_tag >= mesh_.nodes)
            in.fail_at(at, section + " gives a value for node " + std::to_string(tag) + ", which is not defined");
        for (int c = 0; c < h.components; ++c) {
            if (!std::isfinite(v[std::size_t(c)]))
                in.fail_at(at, section + ": node " + std::to_string(tag) + " has a non-finite value");
            if (is_level)
                if (const std::string problem = detail::level_problem(v[0], tag); !problem.empty())
                    in.fail_at(at, problem);
        }
        writer.put(tag - mesh_.first_tag, v);
    }
    writer.flush();
    point_data_.push_back(std::move(d));
}

/// An $ElementData section: the one named `element` (what export writes:
/// each element's input element) by element tag, for the tetrahedra's
/// element numbers; any other skipped.
void BoundedImport::read_element_data(StreamReader& in) {
    const detail::GmshDataHeader h = read_data_header(in, "$ElementData");
    const std::uint64_t record = 4 + 8 * std::uint64_t(h.components);
    in.require_room(h.count, record, "$ElementData '" + h.name + "'");
    if (h.name != "element" || h.components != 1 || element_of_) {
        in.skip(h.count * record, "$ElementData");
        return;
    }
    // A map by element tag: the tags must be about as many as the elements.
    const std::uint64_t span = mesh_.largest_element - std::min(mesh_.least_element, mesh_.largest_element);
    if (span > 2 * mesh_.elements + (1u << 20))
        in.fail("$ElementData 'element': element tags " + std::to_string(mesh_.least_element) + " to " +
                std::to_string(mesh_.largest_element) + " for " + std::to_string(mesh_.elements) +
                " elements are too sparse for an import in bounded memory (import without a memory bound maps "
                "any)");
    element_of_ = std::make_unique<ScratchArray<std::uint64_t>>(directory_, o_.input + " (element map)", span + 1);
    RunWriter<std::uint64_t> writer(*element_of_);
    for (std::uint64_t i = 0; i < h.count; ++i) {
        const std::uint64_t at = in.offset();
        const auto tag = static_cast<std::uint64_t>(in.binary<std::int32_t>("an element tag"));
        const double v = in.binary<double>("a value");
        if (!(v >= 0 && v <= 9007199254740992.0 && v == std::floor(v)))
            in.fail_at(at, "$ElementData 'element': element " + std::to_string(tag) + " has " + std::to_string(v) +
                               ", not an element number");
        if (tag >= mesh_.least_element && tag <= mesh_.largest_element)
            writer.put(tag - mesh_.least_element, static_cast<std::uint64_t>(v) + 1);
    }
    writer.flush();
}

/// A tetrahedron's element number: its tag, or what $ElementData names.
std::uint64_t BoundedImport::input_element(std::uint64_t element) {
    if (!element_of_ || element < mesh_.least_element || element > mesh_.largest_element) return element;
    const std::uint64_t named = element_of_->at(element - mesh_.least_element);
    return named ? named - 1 : element;
}

/// Node `node` as an input vertex: its position, number, level and fields.
Vertex BoundedImport::input_vertex(std::uint64_t node) {
    const Vec3 x = store_->at(node);
    Vertex v = make_input_vertex(x, bits_->rank(node), 0);
    for (PointData& d : point_data_) {
        const std::array<double, 3>& values = d.values->at(node);
        if (d.level)
            v.level = static_cast<std::uint32_t>(values[0]);
        else
            for (int c = 0; c < d.components; ++c)
                v.attributes[d.first + std::size_t(c)] = values[std::size_t(c)];
    }
    return v;
}

void BoundedImport::read_file() {
    StreamReader in(o_.input);
    read_header(in);
    detail::EntityPhysicals physicals;
    bool have_nodes = false, have_elements = false;
    for (std::string section = in.line(); !section.empty(); section = in.line()) {
        const std::uint64_t at = in.offset();
        if (section[0] != '$') in.fail_at(at, "expected a section, found '" + section.substr(0, 40) + "'");
        const std::string end = "$End" + section.substr(1);
        if (section == "$PhysicalNames") {
            // The section's data as the in-memory reader meets it: after
            // its name, from the name line's end.
            detail::read_gmsh_physical_names(o_.input, "\n" + in.until_line(end, 64 << 20), at - 1, mesh_.names);
        } else if (section == "$Entities") {
            detail::read_gmsh_entities(o_.input, "\n" + in.until_line(end, 256 << 20), at - 1, true, physicals);
        } else if (section == "$Nodes") {
            if (have_nodes) in.fail("a second $Nodes section");
            read_nodes(in);
            if (in.line() != end) in.fail("expected '" + end + "'");
            have_nodes = true;
        } else if (section == "$Elements") {
            if (!have_nodes) in.fail("$Elements before $Nodes");
            read_elements(in, physicals);
            if (in.line() != end) in.fail("expected '" + end + "'");
            have_elements = true;
        } else if (section == "$NodeData") {
            if (!have_nodes) in.fail("$NodeData before $Nodes");
            read_node_data(in);
            if (in.line() != end) in.fail("expected '" + end + "'");
        } else if (section == "$ElementData") {
            if (!have_elements)
                in.fail(
                    "$ElementData before $Elements: an import in bounded memory reads it after them (import "
                    "without a memory bound reads it anywhere)");
            read_element_data(in);
            if (in.line() != end) in.fail("expected '" + end + "'");
        } else {
            in.until_line(end, 0);
        }
    }
    if (!have_nodes || !have_elements) in.fail("no $Nodes or no $Elements section");
}

/// Each tetrahedron oriented, its nodes marked used and its key on the curve;
/// its faces for the join where there are tagged triangles.
void BoundedImport::orient_and_key(detail::Spool& keyed, ExternalSorter<FaceRecord, FaceOrder>* faces,
                                   ImportReport& report) {
    std::uint64_t t = 0;
    tets_.for_each_block<FileTet>([&](const FileTet* records, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i, ++t) {
            KeyedTet k{0, records[i].corners, records[i].element, records[i].region};
            std::array<Vec3, 4> p;  // copies: a cache read may evict an earlier corner's block
            for (int c = 0; c < 4; ++c)
                p[c] = store_->at(k.corners[c]);
            if (detail::check_input_tet(o_.input, k.element, {&p[0], &p[1], &p[2], &p[3]})) {
                std::swap(k.corners[2], k.corners[3]);
                std::swap(p[2], p[3]);
                ++report.reoriented;
            }
            k.key = detail::centroid_key({&p[0], &p[1], &p[2], &p[3]}, mesh_.lo, mesh_.hi);
            for (const std::uint64_t c : k.corners)
                bits_->set(c);
            keyed.put(k);
            if (faces)
                for (std::uint32_t f = 0; f < 4; ++f) {
                    const auto& c = kTetFaceCorners[f];
                    faces->push({ascending(k.corners[c[0]], k.corners[c[1]], k.corners[c[2]]), t, f});
                }
        }
    });
}

/// The tagged triangles met with the faces, both sorted by their nodes: a
/// triangle's tag on the one or two faces it is (two: an interior surface,
/// a twin on each side); the first of repeated triangles wins.
void BoundedImport::join_faces(ExternalSorter<FaceRecord, FaceOrder>& faces,
                               ExternalSorter<FaceTag, FaceTagOrder>& tags, ImportReport& report) {
    TriangleRecord tri;
    FaceRecord face;
    bool have_face = faces.next(face);
    bool have_tri = triangles_->next(tri);
    std::vector<FaceRecord> hits;
    while (have_tri) {
        const TriangleRecord first = tri;
        while ((have_tri = triangles_->next(tri)) && tri.nodes.v == first.nodes.v)
            ++report.duplicate_triangles;
        while (have_face && face.nodes.v < first.nodes.v)
            have_face = faces.next(face);
        hits.clear();
        while (have_face && face.nodes.v == first.nodes.v) {
            hits.push_back(face);
            have_face = faces.next(face);
        }
        if (hits.size() > 2)
            throw FormatError(o_.input + ": triangle (element " + std::to_string(first.element) +
                              ") is a face of more than two tetrahedra: the mesh does not conform");
        if (hits.empty())
            ++report.unmatched_triangles;
        else
            ++report.boundary_triangles;
        for (const FaceRecord& h : hits)
            tags.push({h.tet, h.face, first.tag, hits.size() == 2 ? 1u : 0u});
    }
}

void BoundedImport::write_chunks(ExternalSorter<SortedTet, CurveOrder>& sorted, const TetsHeader& header,
                                 ImportReport& report) {
    MeshChunkWriter out(o_.output, header, (mesh_.tets + o_.chunk_tets - 1) / o_.chunk_tets, o_.progress, "import");
    SortedTet s;
    bool more = sorted.next(s);
    while (more) {
        out.begin_chunk();
        for (std::uint64_t i = 0; i < o_.chunk_tets && more; ++i, more = sorted.next(s)) {
            std::array<std::uint32_t, 4> local{};
            for (int c = 0; c < 4; ++c) {
                const std::uint64_t node = s.corners[c];
                local[c] = out.intern(node, [&] { return input_vertex(node); });
            }
            out.add_tet(local, s.tags);
        }
        out.end_chunk();
    }
    report.summary = out.finish();
}

/// Pass 2: every tetrahedron oriented and keyed (to `keyed`), and where
/// there are tagged triangles, its faces joined with them (to `face_tags`).
void BoundedImport::orient_and_tag(detail::Spool& keyed, ExternalSorter<FaceTag, FaceTagOrder>& face_tags,
                                   ImportReport& report) {
    triangles_->finish();
    std::unique_ptr<ExternalSorter<FaceRecord, FaceOrder>> faces;
    if (mesh_.triangles)
        faces = std::make_unique<ExternalSorter<FaceRecord, FaceOrder>>(directory_, o_.input + " (faces)", share_);
    orient_and_key(keyed, faces.get(), report);
    if (faces) {
        faces->finish();
        join_faces(*faces, face_tags, report);
    }
    triangles_.reset();
    face_tags.finish();
}

/// Pass 3: each tetrahedron with its tags, onto the curve; the tags used.
void BoundedImport::sort_along_curve(detail::Spool& keyed, ExternalSorter<FaceTag, FaceTagOrder>& face_tags,
                                     ExternalSorter<SortedTet, CurveOrder>& sorted, std::set<std::uint32_t>& regions,
                                     std::set<std::uint32_t>& boundaries) {
    // The element map's cache has the share the faces' sort held.
    if (element_of_) element_of_->set_cache(share_);
    FaceTag ft;
    bool have_tag = face_tags.next(ft);
    std::uint64_t t = 0;
    keyed.for_each_block<KeyedTet>([&](const KeyedTet* records, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i, ++t) {
            SortedTet s{records[i].key, t, records[i].corners, {}};
            s.tags.element = input_element(records[i].element);
            s.tags.region = records[i].region;
            if (s.tags.region) regions.insert(s.tags.region);
            for (; have_tag && ft.tet == t; have_tag = face_tags.next(ft)) {
                s.tags.faces[ft.face] = ft.tag;
                if (ft.twin) s.tags.twins = static_cast<std::uint8_t>(s.tags.twins | 1u << ft.face);
                boundaries.insert(ft.tag);
            }
            sorted.push(s);
        }
    });
    sorted.finish();
}

/// The output's header: its fields and tags (and the report's).
TetsHeader BoundedImport::header(const std::set<std::uint32_t>& regions, const std::set<std::uint32_t>& boundaries,
                                 ImportReport& report) const {
    TetsHeader header;
    header.generator = o_.generator;
    header.tagged = true;
    header.attribute_count = static_cast<std::uint32_t>(mesh_.field_names.size());
    for (std::size_t a = 0; a < mesh_.field_names.size(); ++a)
        header.attribute_names[a] = mesh_.field_names[a];
    header.tag_names = detail::tag_list(mesh_.names, regions, boundaries);
    report.fields = mesh_.field_names;
    report.dropped_fields = mesh_.dropped_fields;
    for (const PointData& d : point_data_)
        report.levels = report.levels || d.level;
    for (const TagName& name : header.tag_names)
        (name.dimension == 3 ? report.regions : report.boundaries) += 1;
    return header;
}

ImportReport BoundedImport::run() {
    const auto start = std::chrono::steady_clock::now();
    read_file();
    ImportReport report;
    detail::report_read(o_, mesh_.nodes, mesh_.tets, mesh_.other, mesh_.high_order,
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), report);
    detail::Spool keyed(directory_, o_.input + " (keyed tetrahedra)");
    ExternalSorter<FaceTag, FaceTagOrder> face_tags(directory_, o_.input + " (face tags)", share_);
    orient_and_tag(keyed, face_tags, report);
    report.vertices = bits_->rank_all();
    ExternalSorter<SortedTet, CurveOrder> sorted(directory_, o_.input + " (curve order)", share_);
    std::set<std::uint32_t> regions, boundaries;
    sort_along_curve(keyed, face_tags, sorted, regions, boundaries);
    const TetsHeader h = header(regions, boundaries, report);
    // The point data's caches share what the sorts no longer hold.
    for (PointData& d : point_data_)
        d.values->set_cache(2 * share_ / point_data_.size());
    write_chunks(sorted, h, report);
    return report;
}

}  // namespace

namespace detail {

ImportReport import_mesh_bounded(const ImportOptions& o) {
    if (lowercase_extension(o.input) != ".msh")
        throw SettingError(o.input +
                           ": an import in bounded memory reads binary Gmsh MSH 4.1 files (.msh); import "
                           "without a memory bound reads the others");
    if (o.memory_bytes < (std::uint64_t(1) << 20))
        throw SettingError("an import's memory bound must be at least 1 MiB, not " + std::to_string(o.memory_bytes) +
                           " bytes");
    return BoundedImport(o).run();
}

}  // namespace detail
}  // namespace tetstream
