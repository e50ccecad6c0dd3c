// tetstream import in bounded memory: a binary Gmsh MSH 4.1 file, or a .vtu
// whose arrays are binary, larger than memory into the .tets file the
// in-memory import (import_mesh.cpp) makes of it, byte for byte (for .msh,
// where the file's node tags ascend through it, as Gmsh writes them).
//
// The file is read once, in order (a .vtu: its XML, then each array from its
// place in the file by a reader of its own, side by side, decoding base64 and
// inflating zlib blocks as it goes). Node coordinates, and each $NodeData
// section's or point array's values, go to scratch arrays by node; the
// $ElementData element map and each $ElementData carried to one by element
// tag; a .vtu's cell arrays to one by tetrahedron; tetrahedra (with a
// .msh's elementary entities) and tagged triangles to scratch files. Every
// tetrahedron's corners are then fetched through a bounded cache of node
// blocks (Gmsh's node order is spatially coherent), checked and oriented by
// the in-memory import's rule, and keyed by its centroid on the Hilbert
// curve. Boundary tags come from a sort-merge join of the tagged triangles
// with the tetrahedra's faces, both sorted by their corners; the tetrahedra,
// with their tags, are sorted by key externally (external_sort.h), their
// cell values by a sort of their own beside them, and cut into chunks,
// whose vertices come through the caches again. Memory: the budget (the
// sorts and the caches), two bits a node (which nodes are defined, then
// which are used, and their ranks), and one chunk.
#include <algorithm>

#include <unistd.h>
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
#include "stream_reader.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/printable.h"
#include "tetstream/core/topology.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/external_sort.h"
#include "tetstream/stream/mesh_chunker.h"
#include "tetstream/stream/mesh_jobs.h"
#include "vtu_arrays.h"

namespace tetstream {
namespace {

namespace fs = std::filesystem;
using detail::ByteCursor;
using detail::fail_at;
using detail::StreamReader;
using detail::VtuArray;
using detail::VtuHead;
using detail::VtuValues;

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
// A .msh's elementary entity rides in the records (in their padding but
// in SortedTet's) rather than in the cell values' own sort, which a mesh
// with no other cell data then does without.
struct FileTet {  // as the file gives it: node indices, its element, region and entity
    std::array<std::uint64_t, 4> corners;
    std::uint64_t element;
    std::uint32_t region;
    std::int32_t entity;
};
struct KeyedTet {  // oriented, with its place on the curve
    std::uint64_t key;
    std::array<std::uint64_t, 4> corners;
    std::uint64_t element;
    std::uint32_t region;
    std::int32_t entity;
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
struct SortedTet {  // what a chunk is cut from: its tags but the cell values (by index, apart)
    std::uint64_t key, index;
    std::array<std::uint64_t, 4> corners;
    std::uint64_t element;
    std::array<std::uint32_t, 4> faces;
    std::uint32_t region;
    std::int32_t entity;
    std::uint8_t twins;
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
struct SortedCells {  // a tetrahedron's cell values, sorted beside its SortedTet
    std::uint64_t key, index;
    std::array<double, kMaxCellValues> values;
};
struct CellsCurveOrder {
    bool operator()(const SortedCells& a, const SortedCells& b) const {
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
    std::vector<std::string> field_names, dropped_fields, dropped_cell_data, cell_names;
};

using CellValues = std::array<double, kMaxCellValues>;

/// A .vtu's tetrahedra's cell values by their place in the file: `values`
/// doubles a tetrahedron on disk (not kMaxCellValues), written in order
/// (flush() after the last) as the cells are read, read back in order as
/// the tetrahedra go onto the curve.
class CellValueStore {
public:
    CellValueStore(const std::string& directory, const std::string& label, std::uint64_t tets, std::size_t values)
        : array_(directory, label, tets * values), values_(values), writer_(array_) {}
    void put(std::uint64_t tet, const CellValues& v) {
        for (std::size_t i = 0; i < values_; ++i)
            writer_.put(tet * values_ + i, v[i]);
    }
    void flush() { writer_.flush(); }
    CellValues at(std::uint64_t tet) {
        CellValues v{};
        for (std::size_t i = 0; i < values_; ++i)
            v[i] = array_.at(tet * values_ + i);
        return v;
    }

private:
    ScratchArray<double> array_;
    std::size_t values_;
    RunWriter<double> writer_;
};

/// An $ElementData section carried as cell values: its values by element
/// tag, and the first cell value they fill.
struct ElementDataColumn {
    std::size_t first = 0;
    int components = 1;
    std::unique_ptr<ScratchArray<std::array<double, 3>>> values;  // by element tag: 0 where not listed
};

/// A $NodeData section kept: its values by node, and where they go among a
/// vertex's attributes (the level where `level`).
struct PointData {
    PointData(bool is_level, std::size_t first_attribute, int values_a_node, const std::string& directory,
              const std::string& input, std::uint64_t nodes)
        : level(is_level),
          first(first_attribute),
          components(values_a_node),
          values(std::make_unique<ScratchArray<std::array<double, 3>>>(directory, input + " (point data)", nodes)) {}
    /// Why `v` cannot be node `node`'s values (empty where it can): the
    /// in-memory import's rules.
    std::string problem(const std::array<double, 3>& v, std::uint64_t node) const {
        for (int c = 0; c < components; ++c)
            if (!std::isfinite(v[std::size_t(c)])) return "node " + std::to_string(node) + " has a non-finite value";
        return level ? detail::level_problem(v[0], node) : std::string();
    }

    bool level = false;
    std::size_t first = 0;  // attribute
    int components = 1;
    std::unique_ptr<ScratchArray<std::array<double, 3>>> values;
};

/// A cell's region: a whole number below 10^18, 0 or below none; above
/// 2^31 - 1 refused on a cell import keeps (the in-memory import's rule).
std::uint32_t vtu_region(VtuValues& regions, bool kept) {
    const std::uint64_t at = regions.offset();
    const double r = regions.next();
    if (r != std::floor(r) || !(std::fabs(r) < 1e18)) regions.fail(at, "(cell array): a value is not a whole number");
    if (kept && r > 2147483647.0)
        regions.fail(at, "(cell array): region " + std::to_string(static_cast<long long>(r)) + " is above 2^31 - 1");
    return kept && r > 0 ? static_cast<std::uint32_t>(r) : 0;
}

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
    void read_msh();
    void read_vtu();
    void make_node_store(std::uint64_t count);
    std::string grow_box(const Vec3& x);
    void read_vtu_points(const VtuHead& h);
    void read_vtu_point_data(const VtuHead& h);
    void read_vtu_cells(const VtuHead& h);
    void read_header(StreamReader& in);
    void read_nodes(StreamReader& in);
    void read_elements(StreamReader& in, const detail::EntityPhysicals& physicals);
    detail::GmshDataHeader read_data_header(StreamReader& in, const std::string& kind);
    void read_node_data(StreamReader& in);
    void read_element_data(StreamReader& in);
    void read_element_column(StreamReader& in, const detail::GmshDataHeader& h, std::size_t first);
    std::uint64_t element_span(StreamReader& in, const std::string& section) const;
    void read_vtu_cell_values(const VtuHead& h, std::vector<std::unique_ptr<VtuValues>>& readers);
    std::uint64_t input_element(std::uint64_t element);
    CellValues element_cells(std::uint64_t element);
    Vertex input_vertex(std::uint64_t node);
    void orient_and_key(detail::Spool& keyed, ExternalSorter<FaceRecord, FaceOrder>* faces, ImportReport& report);
    void orient_and_tag(detail::Spool& keyed, ExternalSorter<FaceTag, FaceTagOrder>& face_tags, ImportReport& report);
    void sort_along_curve(detail::Spool& keyed, ExternalSorter<FaceTag, FaceTagOrder>& face_tags,
                          ExternalSorter<SortedTet, CurveOrder>& sorted, std::set<std::uint32_t>& regions,
                          std::set<std::uint32_t>& boundaries);
    CellValues cells_of(std::uint64_t tet, std::uint64_t element);
    TetsHeader header(const std::set<std::uint32_t>& regions, const std::set<std::uint32_t>& boundaries,
                      ImportReport& report) const;
    void join_faces(ExternalSorter<FaceRecord, FaceOrder>& faces, ExternalSorter<FaceTag, FaceTagOrder>& tags,
                    ImportReport& report);
    void write_chunks(ExternalSorter<SortedTet, CurveOrder>& sorted, const TetsHeader& header, ImportReport& report);
    using CellSorter = ExternalSorter<SortedCells, CellsCurveOrder>;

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
    std::vector<ElementDataColumn> columns_;                   // the $ElementData carried
    detail::GmshEntitySlot entity_;                            // a .msh's tetrahedra's entities' cell value
    std::unique_ptr<CellValueStore> cells_;                    // a .vtu's, by tetrahedron, in file order
    std::unique_ptr<CellSorter> sorted_cells_;                 // every mesh's with cell data, on the curve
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
    mesh_.first_tag = min_tag;
    make_node_store(count);
    RunWriter<Vec3> writer(*store_);
    std::uint64_t seen = 0;
    for (std::uint64_t b = 0; b < blocks; ++b) {
        const int dim = in.binary<std::int32_t>("an entity dimension");
        in.binary<std::int32_t>("an entity tag");
        const int parametric = in.binary<std::int32_t>("the parametric flag");
        const auto n = in.binary<std::uint64_t>("the nodes in a block");
        if (n > count - seen) in.fail("a node block of " + std::to_string(n) + " nodes, beyond the node count");
        ByteCursor tags(in.path(), in.offset());
        in.skip(n * 8, "a node block's tags");
        const int extra = parametric ? std::max(0, std::min(dim, 3)) : 0;
        for (std::uint64_t i = 0; i < n; ++i) {
            const std::uint64_t at = in.offset();
            const std::uint64_t tag = tags.value<std::uint64_t>("a node block's tags");
            Vec3 x;
            in.read(x.data(), sizeof x, "a coordinate");
            in.skip(std::uint64_t(extra) * 8, "a node's parameters");
            if (tag < min_tag || tag > max_tag)
                in.fail_at(at, "node " + std::to_string(tag) + " is outside the section's tags " +
                                   std::to_string(min_tag) + " to " + std::to_string(max_tag));
            const std::uint64_t index = tag - min_tag;
            if (!bits_->set(index)) in.fail_at(at, "node tag " + std::to_string(tag) + " appears twice");
            if (const std::string problem = grow_box(x); !problem.empty())
                in.fail_at(at, "node " + std::to_string(tag) + problem);
            writer.put(index, x);
        }
        seen += n;
    }
    writer.flush();
    if (seen != count)
        in.fail("the node blocks hold " + std::to_string(seen) + " nodes, the section says " + std::to_string(count));
    bits_->clear();  // from here on: which nodes the tetrahedra use
}

/// Grows the nodes' box by `x`; empty, or why `x` is not a position
/// tetstream takes.
std::string BoundedImport::grow_box(const Vec3& x) {
    for (int a = 0; a < 3; ++a)
        if (!is_coordinate_in_range(x[a]))
            return " has coordinate " + std::to_string(x[a]) +
                   ", beyond the coordinates tetstream takes (rescale the mesh)";
    for (int a = 0; a < 3; ++a) {
        mesh_.lo[a] = std::min(mesh_.lo[a], x[a]);
        mesh_.hi[a] = std::max(mesh_.hi[a], x[a]);
    }
    return {};
}

/// The scratch array of `count` nodes' coordinates, and their bits.
void BoundedImport::make_node_store(std::uint64_t count) {
    mesh_.nodes = count;
    store_ = std::make_unique<ScratchArray<Vec3>>(directory_, o_.input + " (nodes)", count);
    store_->set_cache(3 * share_);
    bits_ = std::make_unique<NodeBits>(count);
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
        if (tet && n) entity_.claim(mesh_.cell_names, mesh_.dropped_cell_data);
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
                tets_.put(FileTet{{nodes[1], nodes[2], nodes[3], nodes[4]}, element, region, entity});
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
    bool seen = detail::holds_array(mesh_.field_names, h.name);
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
    PointData d(is_level, first, h.components, directory_, o_.input, mesh_.nodes);
    RunWriter<std::array<double, 3>> writer(*d.values);
    for (std::uint64_t i = 0; i < h.count; ++i) {
        const std::uint64_t at = in.offset();
        const auto tag = static_cast<std::uint64_t>(in.binary<std::int32_t>("a node tag"));
        std::array<double, 3> v{};
        in.read(v.data(), 8 * std::size_t(h.components), "a value");
        if (tag < mesh_.first_tag || tag - mesh_.first_tag >= mesh_.nodes)
            in.fail_at(at, section + " gives a value for node " + std::to_string(tag) + ", which is not defined");
        if (const std::string problem = d.problem(v, tag); !problem.empty()) in.fail_at(at, section + ": " + problem);
        writer.put(tag - mesh_.first_tag, v);
    }
    writer.flush();
    point_data_.push_back(std::move(d));
}

/// The span of the element tags, checked to be about as many as the
/// elements: a map by tag must fit the disk.
std::uint64_t BoundedImport::element_span(StreamReader& in, const std::string& section) const {
    const std::uint64_t span = mesh_.largest_element - std::min(mesh_.least_element, mesh_.largest_element);
    if (span > 2 * mesh_.elements + (1u << 20))
        in.fail(section + ": element tags " + std::to_string(mesh_.least_element) + " to " +
                std::to_string(mesh_.largest_element) + " for " + std::to_string(mesh_.elements) +
                " elements are too sparse for an import in bounded memory (import without a memory bound maps "
                "any)");
    return span;
}

/// An $ElementData section: the one named `element` (what export writes:
/// each element's input element) by element tag, for the tetrahedra's
/// element numbers; one carried as cell values (GmshEntitySlot::
/// claim_section: the first `gmsh:geometrical` as the entities, or by
/// claim_element_data), by element tag too; any other skipped.
void BoundedImport::read_element_data(StreamReader& in) {
    const detail::GmshDataHeader h = read_data_header(in, "$ElementData");
    const std::uint64_t record = 4 + 8 * std::uint64_t(h.components);
    in.require_room(h.count, record, "$ElementData '" + h.name + "'");
    const bool is_element = h.name == "element" && h.components == 1 && !element_of_;
    if (const std::ptrdiff_t first =
            entity_.claim_section(mesh_.cell_names, mesh_.dropped_cell_data, h.name, h.components);
        first >= 0)
        return read_element_column(in, h, std::size_t(first));
    if (!is_element) {
        in.skip(h.count * record, "$ElementData");
        return;
    }
    const std::uint64_t span = element_span(in, "$ElementData 'element'");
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

/// An $ElementData section carried as cell values `first`.. : its values
/// by element tag (the in-memory import's rules: finite; a tag given twice,
/// its last values).
void BoundedImport::read_element_column(StreamReader& in, const detail::GmshDataHeader& h, std::size_t first) {
    const std::string section = "$ElementData '" + h.name + "'";
    const std::uint64_t span = element_span(in, section);
    ElementDataColumn& column = columns_.emplace_back();
    column.first = first;
    column.components = h.components;
    column.values =
        std::make_unique<ScratchArray<std::array<double, 3>>>(directory_, o_.input + " (" + section + ")", span + 1);
    RunWriter<std::array<double, 3>> writer(*column.values);
    for (std::uint64_t i = 0; i < h.count; ++i) {
        const std::uint64_t at = in.offset();
        const auto tag = static_cast<std::uint64_t>(in.binary<std::int32_t>("an element tag"));
        std::array<double, 3> v{};
        for (int c = 0; c < h.components; ++c)
            v[std::size_t(c)] = in.binary<double>("a value");
        for (int c = 0; c < h.components; ++c)
            if (!std::isfinite(v[std::size_t(c)]))
                in.fail_at(at, section + ": element " + std::to_string(tag) + " has a non-finite value");
        if (tag >= mesh_.least_element && tag <= mesh_.largest_element) writer.put(tag - mesh_.least_element, v);
    }
    writer.flush();
}

/// A tetrahedron's element number: its tag, or what $ElementData names.
std::uint64_t BoundedImport::input_element(std::uint64_t element) {
    if (!element_of_ || element < mesh_.least_element || element > mesh_.largest_element) return element;
    const std::uint64_t named = element_of_->at(element - mesh_.least_element);
    return named ? named - 1 : element;
}

/// Tetrahedron `tet`'s cell values, read in file order: a .vtu's, or what
/// $ElementData gives its element tag `element`.
CellValues BoundedImport::cells_of(std::uint64_t tet, std::uint64_t element) {
    return cells_ ? cells_->at(tet) : element_cells(element);
}

/// The cell values $ElementData gives element tag `element` (0 where a
/// section does not list it).
CellValues BoundedImport::element_cells(std::uint64_t element) {
    CellValues cell{};
    if (element < mesh_.least_element || element > mesh_.largest_element) return cell;
    for (ElementDataColumn& column : columns_) {
        const std::array<double, 3>& v = column.values->at(element - mesh_.least_element);
        for (int c = 0; c < column.components; ++c)
            cell[column.first + std::size_t(c)] = v[std::size_t(c)];
    }
    return cell;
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

void BoundedImport::read_msh() {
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

/// A .vtu file, read as the in-memory import reads it (add_vtk_grid):
/// the points, then each point data array, then the cells, each array
/// from its place in the appended data.
void BoundedImport::read_vtu() {
    const VtuHead h = detail::read_vtu_head(o_.input);
    read_vtu_points(h);
    read_vtu_point_data(h);
    read_vtu_cells(h);
}

void BoundedImport::read_vtu_points(const VtuHead& h) {
    make_node_store(h.points);
    VtuValues xyz(o_.input, h, h.coordinates, 3 * h.points);
    RunWriter<Vec3> writer(*store_);
    for (std::uint64_t i = 0; i < h.points; ++i) {
        const std::uint64_t at = xyz.offset();
        Vec3 x;
        for (double& c : x)
            c = xyz.next();
        if (const std::string problem = grow_box(x); !problem.empty())
            xyz.fail(at, "point " + std::to_string(i) + problem);
        writer.put(i, x);
    }
    writer.flush();
}

/// Point data: `level` the points' levels, every other array of 1 or 3
/// components a field (claim_field), as the in-memory import takes them.
void BoundedImport::read_vtu_point_data(const VtuHead& h) {
    for (const VtuArray& a : h.point_data) {
        const bool is_level = a.name == "level" && a.components == 1;
        const std::size_t first = mesh_.field_names.size();
        if (!is_level) {
            if (a.components < 1 || a.components > 9)
                fail_at(o_.input, a.tag, "point array '" + a.name + "' has a bad number of components");
            if (!detail::claim_field(mesh_.field_names, mesh_.dropped_fields, a.name.empty() ? "field" : a.name,
                                     a.components))
                continue;
        }
        VtuValues values(o_.input, h, a, h.points * std::uint64_t(a.components));
        PointData d(is_level, first, a.components, directory_, o_.input, h.points);
        RunWriter<std::array<double, 3>> writer(*d.values);
        for (std::uint64_t i = 0; i < h.points; ++i) {
            const std::uint64_t at = values.offset();
            std::array<double, 3> v{};
            for (int c = 0; c < a.components; ++c)
                v[std::size_t(c)] = values.next();
            if (const std::string problem = d.problem(v, i); !problem.empty())
                values.fail(at, "(point data): " + problem);
            writer.put(i, v);
        }
        writer.flush();
        point_data_.push_back(std::move(d));
    }
}

/// The cells: tetrahedra (by their corners, of any order) in their regions,
/// triangles with a region as boundaries; regions from the first cell
/// array of kVtkRegionArrays, element numbers from `element` or the index.
void BoundedImport::read_vtu_cells(const VtuHead& h) {
    VtuValues offsets(o_.input, h, h.offsets, h.cells), types(o_.input, h, h.types, h.cells);
    VtuValues connectivity(o_.input, h, h.connectivity, 0);
    if (h.points == 0 && connectivity.count())
        connectivity.fail(connectivity.offset(), "refers to points, and there are none");
    std::vector<std::string> cell_names;
    for (const VtuArray& a : h.cell_data)
        cell_names.push_back(a.name);
    std::vector<std::unique_ptr<VtuValues>> values;
    read_vtu_cell_values(h, values);
    std::unique_ptr<VtuValues> regions, elements;
    const std::string region_name = detail::vtk_region_array(cell_names);
    for (const VtuArray& a : h.cell_data) {
        if (!region_name.empty() && a.name == region_name && !regions)
            regions = std::make_unique<VtuValues>(o_.input, h, a, h.cells);
        if (a.name == "element" && !elements) elements = std::make_unique<VtuValues>(o_.input, h, a, h.cells);
    }
    std::uint64_t start = 0;
    std::array<std::uint64_t, 4> v{};
    for (std::uint64_t c = 0; c < h.cells; ++c) {
        const std::uint64_t at = offsets.offset();
        const std::uint64_t end = offsets.whole(double(connectivity.count()));
        if (end < start) offsets.fail(at, "cell " + std::to_string(c) + " has bad offsets");
        const auto type = static_cast<int>(types.whole(255));
        const int kept = detail::vtk_corners(type, end - start);
        const std::uint32_t region = regions ? vtu_region(*regions, kept != 0) : 0;
        const std::uint64_t element = elements ? elements->whole(9007199254740992.0) : c;
        for (std::uint64_t k = 0; k < end - start; ++k) {
            const std::uint64_t node = connectivity.whole(double(h.points ? h.points - 1 : 0));
            if (k < 4) v[k] = node;
        }
        CellValues cell{};
        for (std::size_t k = 0, i = 0; k < values.size(); ++k)
            for (std::uint64_t j = 0; j < values[k]->count() / h.cells; ++j, ++i) {
                const std::uint64_t value_at = values[k]->offset();
                cell[i] = values[k]->next();
                if (!std::isfinite(cell[i]))
                    values[k]->fail(value_at, "(cell array): cell " + std::to_string(c) + " has a non-finite value");
            }
        if (kept == 4) {
            if (cells_) cells_->put(mesh_.tets, cell);
            tets_.put(FileTet{v, element, region, 0});
            ++mesh_.tets;
        } else if (kept == 3 && region) {
            triangles_->push({ascending(v[0], v[1], v[2]), mesh_.triangles++, element, region});
        } else {
            mesh_.other[detail::vtk_kind(type)] += 1;
        }
        if (kept && (kept != 3 || region) && type != 10 && type != 5) mesh_.high_order[detail::vtk_kind(type)] += 1;
        start = end;
    }
    if (start != connectivity.count())
        connectivity.fail(connectivity.offset(), "has the wrong size: " + std::to_string(connectivity.count()) +
                                                     " values, the last offset is " + std::to_string(start));
    if (cells_) cells_->flush();
}

/// The cell arrays carried (detail::vtk_carried_cell_arrays: the in-memory
/// import's rule), a reader each, and the scratch array of the
/// tetrahedra's cell values they fill.
void BoundedImport::read_vtu_cell_values(const VtuHead& h, std::vector<std::unique_ptr<VtuValues>>& readers) {
    std::vector<std::pair<std::string, int>> arrays;
    for (const VtuArray& a : h.cell_data)  // a type the reader cannot read: 0 components, not carried
        arrays.emplace_back(a.name, detail::vtk_type(a.type).bytes ? a.components : 0);
    for (const detail::CarriedCellArray& carried :
         detail::vtk_carried_cell_arrays(arrays, mesh_.cell_names, mesh_.dropped_cell_data))
        for (const VtuArray& a : h.cell_data)
            if (a.name == carried.name) {
                readers.push_back(
                    std::make_unique<VtuValues>(o_.input, h, a, h.cells * std::uint64_t(carried.components)));
                break;
            }
    if (!readers.empty())
        cells_ =
            std::make_unique<CellValueStore>(directory_, o_.input + " (cell values)", h.cells, mesh_.cell_names.size());
}

/// Each tetrahedron oriented, its nodes marked used and its key on the curve;
/// its faces for the join where there are tagged triangles.
void BoundedImport::orient_and_key(detail::Spool& keyed, ExternalSorter<FaceRecord, FaceOrder>* faces,
                                   ImportReport& report) {
    std::uint64_t t = 0;
    tets_.for_each_block<FileTet>([&](const FileTet* records, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i, ++t) {
            KeyedTet k{0, records[i].corners, records[i].element, records[i].region, records[i].entity};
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
            OriginTags tags;
            tags.element = s.element;
            tags.region = s.region;
            tags.faces = s.faces;
            tags.twins = s.twins;
            if (sorted_cells_) {
                SortedCells cells;
                if (!sorted_cells_->next(cells) || cells.index != s.index)
                    throw IoError(o_.input + ": the cell values' sort lost its place (a scratch file changed?)");
                tags.cells = cells.values;
            }
            if (entity_.from_elements()) tags.cells[std::size_t(entity_.index)] = s.entity;
            out.add_tet(local, tags);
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
    // The element map's and the $ElementData's caches have the share the
    // faces' sort held, halved where the cell values have a sort of their
    // own: so they follow the curve without a read out of order.
    const bool cells = cells_ || !columns_.empty();
    const std::size_t caches = cells ? share_ / 2 : share_;
    if (element_of_) element_of_->set_cache(caches / (1 + columns_.size()));
    for (ElementDataColumn& column : columns_)
        column.values->set_cache(caches / (1 + columns_.size()));
    if (cells) sorted_cells_ = std::make_unique<CellSorter>(directory_, o_.input + " (cell values)", share_ / 2);
    FaceTag ft;
    bool have_tag = face_tags.next(ft);
    std::uint64_t t = 0;
    keyed.for_each_block<KeyedTet>([&](const KeyedTet* records, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i, ++t) {
            SortedTet s{
                records[i].key,    t, records[i].corners, input_element(records[i].element), {}, records[i].region,
                records[i].entity, 0};
            if (s.region) regions.insert(s.region);
            for (; have_tag && ft.tet == t; have_tag = face_tags.next(ft)) {
                s.faces[ft.face] = ft.tag;
                if (ft.twin) s.twins = static_cast<std::uint8_t>(s.twins | 1u << ft.face);
                boundaries.insert(ft.tag);
            }
            if (cells) sorted_cells_->push({s.key, t, cells_of(t, records[i].element)});
            sorted.push(s);
        }
    });
    sorted.finish();
    if (cells) sorted_cells_->finish();
    cells_.reset();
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
    header.cell_names = mesh_.cell_names;
    report.cell_values = mesh_.cell_names;
    report.fields = mesh_.field_names;
    report.dropped_fields = mesh_.dropped_fields;
    report.dropped_cell_data = mesh_.dropped_cell_data;
    for (const PointData& d : point_data_)
        report.levels = report.levels || d.level;
    for (const TagName& name : header.tag_names)
        (name.dimension == 3 ? report.regions : report.boundaries) += 1;
    return header;
}

ImportReport BoundedImport::run() {
    const auto start = std::chrono::steady_clock::now();
    if (detail::lowercase_extension(o_.input) == ".vtu")
        read_vtu();
    else
        read_msh();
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
    // (less the half share the cell values' merge holds).
    const std::size_t point_share = 2 * share_ - (sorted_cells_ ? share_ / 2 : 0);
    for (PointData& d : point_data_)
        d.values->set_cache(point_share / point_data_.size());
    write_chunks(sorted, h, report);
    return report;
}

}  // namespace

namespace detail {

ImportReport import_mesh_bounded(const ImportOptions& o) {
    const std::string extension = lowercase_extension(o.input);
    if (extension != ".msh" && extension != ".vtu")
        throw SettingError(o.input +
                           ": an import in bounded memory reads binary Gmsh MSH 4.1 files (.msh) and .vtu files "
                           "with binary arrays; import without a memory bound reads the others");
    if (o.memory_bytes < (std::uint64_t(1) << 20))
        throw SettingError("an import's memory bound must be at least 1 MiB, not " + std::to_string(o.memory_bytes) +
                           " bytes");
    return BoundedImport(o).run();
}

}  // namespace detail
}  // namespace tetstream
