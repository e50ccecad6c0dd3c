// tetstream — the structure check of an OpenVDB file; see vdb_file_check.h.
//
// The layout walked here is OpenVDB 10's, read from its io::File,
// io::Archive, io::GridDescriptor, MetaMap, io::DelayedLoadMetadata,
// math::Transform, tree::RootNode/InternalNode/LeafNode and
// io::readCompressedValues: each step below names the reader it mirrors.
#include "tetstream/criteria/vdb_file_check.h"

#include "tetstream/core/printable.h"

#include <openvdb/Metadata.h>
#include <openvdb/io/Compression.h>
#include <openvdb/openvdb.h>

#include <array>
#include <bit>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>

namespace tetstream {
namespace {

constexpr std::int64_t kVdbMagic = 0x56444220;  // "VDB " (OPENVDB_MAGIC)
constexpr std::uint32_t kOldestFormat = 222;    // OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION
constexpr std::uint32_t kNewestFormat = openvdb::OPENVDB_FILE_VERSION;
constexpr std::uint32_t kLongestName = 1u << 16;  // names and type names; values may be longer
constexpr std::uint64_t kSkipThroughBytes = 1u << 16;  // skips read through, not sought over

/// Bytes read in order from [start, end) of a seekable stream, every read
/// checked against `end` before it happens.
class Reader {
public:
    Reader(std::istream& in, std::uint64_t size, const std::string& label) : in_(in), end_(size), label_(label) {}

    [[noreturn]] void fail(const std::string& what) const {
        throw GridError(label_ + (grid_.empty() ? "" : ": grid '" + printable(grid_) + "'") + ": byte " + std::to_string(pos_) +
                        ": " + what);
    }
    void set_grid(const std::string& name) { grid_ = name; }
    std::uint64_t position() const { return pos_; }
    std::uint64_t left() const { return end_ - pos_; }

    void need(std::uint64_t bytes, const char* what) const {
        if (bytes > left())
            fail(std::string(what) + " needs " + std::to_string(bytes) + " bytes, the file has " +
                 std::to_string(left()) + " left (truncated or damaged)");
    }
    void read(void* out, std::uint64_t bytes, const char* what) {
        need(bytes, what);
        if (!in_.read(static_cast<char*>(out), static_cast<std::streamsize>(bytes))) fail("cannot read");
        pos_ += bytes;
    }
    template <class T>
    T value(const char* what) {
        T v;
        read(&v, sizeof v, what);
        return v;
    }
    void skip(std::uint64_t bytes, const char* what) {
        need(bytes, what);
        pos_ += bytes;
        // A seek drops the stream's buffer, and most skips (a leaf node's
        // compressed values) are a few kilobytes: reading through them is
        // several times faster than a system call each.
        if (bytes <= kSkipThroughBytes && in_.ignore(static_cast<std::streamsize>(bytes))) return;
        in_.clear();
        in_.seekg(static_cast<std::streamoff>(pos_));
    }
    void seek(std::uint64_t to, const char* what) {
        if (to > end_) fail(std::string(what) + " lies past the end of the file");
        pos_ = to;
        in_.seekg(static_cast<std::streamoff>(pos_));
    }
    /// util/Name.h readString: a u32 length and the bytes.
    std::string string(const char* what, std::uint64_t longest = kLongestName) {
        const auto n = value<std::uint32_t>(what);
        if (n > longest) fail(std::string(what) + " is " + std::to_string(n) + " bytes long (damaged length)");
        std::string s(n, '\0');
        read(s.data(), n, what);
        return s;
    }
    /// The reads of one grid end at `end` (its descriptor's end position).
    void limit(std::uint64_t end) { end_ = end; }

private:
    std::istream& in_;
    std::uint64_t pos_ = 0, end_;
    std::string label_, grid_;
};

/// The 16-byte header of a blosc chunk must declare the sizes OpenVDB
/// decodes it with: blosc_decompress_ctx takes no source size and trusts
/// the header's.
void check_blosc_header(Reader& r, std::uint64_t chunk_bytes, std::uint64_t decoded_bytes, bool padded = false) {
    if (chunk_bytes < 16) r.fail("a blosc chunk of " + std::to_string(chunk_bytes) + " bytes has no header");
    std::array<std::uint8_t, 16> h;
    r.read(h.data(), 16, "a blosc header");
    std::uint32_t nbytes, cbytes;
    std::memcpy(&nbytes, h.data() + 4, 4);
    std::memcpy(&cbytes, h.data() + 12, 4);
    // points::bloscCompress pads an array of fewer than 128 bytes to 128
    // (and bloscDecompress accepts that): the delayed-load arrays use it.
    const bool padded_fits = padded && nbytes == 128 && decoded_bytes < 128;
    if ((nbytes != decoded_bytes && !padded_fits) || cbytes != chunk_bytes)
        r.fail("a blosc chunk declares " + std::to_string(cbytes) + " bytes decoding to " + std::to_string(nbytes) +
               ", where the file has " + std::to_string(chunk_bytes) + " decoding to " +
               std::to_string(decoded_bytes));
    r.skip(chunk_bytes - 16, "a blosc chunk");
}

/// io::readData: `bytes` of values, raw or as one zip or blosc chunk
/// (a u64 size, negative for a chunk stored raw).
void skip_data(Reader& r, std::uint64_t bytes, std::uint32_t compression) {
    if (!(compression & (openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ZIP))) {
        r.skip(bytes, "the node's values");
        return;
    }
    const auto n = r.value<std::int64_t>("a compressed chunk's size");
    if (n <= 0) {
        if (n != -static_cast<std::int64_t>(bytes))
            r.fail("a chunk stored raw declares size " + std::to_string(n) + ", where the node holds " +
                   std::to_string(bytes) + " bytes");
        r.skip(bytes, "the node's values");
    } else if (compression & openvdb::io::COMPRESS_BLOSC) {
        r.need(static_cast<std::uint64_t>(n), "a blosc chunk");
        check_blosc_header(r, static_cast<std::uint64_t>(n), bytes);
    } else {
        r.skip(static_cast<std::uint64_t>(n), "a zip chunk");
    }
}

struct TreeLayout {
    std::uint64_t value_bytes;  ///< sizeof(ValueType)
    std::uint64_t half_bytes;   ///< a value as a half (or the value, for no half)
    bool half;
    std::uint32_t compression;
};

/// io::readCompressedValues over `count` values with `active` of them on.
void skip_compressed_values(Reader& r, const TreeLayout& t, std::uint64_t count, std::uint64_t active) {
    const auto metadata = r.value<std::uint8_t>("a node's compression flag");
    if (metadata > 6) r.fail("a node's compression flag is " + std::to_string(metadata) + " (0 to 6)");
    if (metadata == 2 || metadata == 4 || metadata == 5) r.skip(t.value_bytes, "an inactive value");
    if (metadata == 5) r.skip(t.value_bytes, "an inactive value");
    if (metadata >= 3 && metadata <= 5) r.skip(count / 8, "a selection mask");
    const bool mask_compressed = t.compression & openvdb::io::COMPRESS_ACTIVE_MASK;
    const std::uint64_t stored = mask_compressed && metadata != 6 ? active : count;
    if (t.half && stored < 1) return;  // HalfReader reads nothing
    skip_data(r, stored * (t.half ? t.half_bytes : t.value_bytes), t.compression);
}

/// A NodeMask's words, and the number of bits on.
std::uint64_t read_mask(Reader& r, std::vector<std::uint64_t>& words, std::uint64_t bits, const char* what) {
    words.resize(bits / 64);
    r.read(words.data(), bits / 8, what);
    std::uint64_t on = 0;
    for (std::uint64_t w : words)
        on += static_cast<std::uint64_t>(std::popcount(w));
    return on;
}

/// The tree below the root: InternalNode<5>, InternalNode<4>, LeafNode<3>.
class TreeWalk {
public:
    TreeWalk(Reader& r, const TreeLayout& t) : r_(r), t_(t) {}

    /// RootNode::readTopology (format >= 213), then the buffers.
    std::uint64_t walk() {
        if (r_.value<std::int32_t>("the tree's buffer count") != 1)  // TreeBase::readTopology
            r_.fail("the tree's buffer count is not 1");
        r_.skip(t_.value_bytes, "the background value");
        const auto tiles = r_.value<std::uint32_t>("the root's tile count");
        const auto children = r_.value<std::uint32_t>("the root's child count");
        r_.need(std::uint64_t(tiles) * (12 + t_.value_bytes + 1), "the root's tiles");
        r_.need(std::uint64_t(children) * (12 + 2 * 4096), "the root's children");
        for (std::uint32_t i = 0; i < tiles; ++i) {
            origin("a root tile");
            r_.skip(t_.value_bytes, "a root tile's value");
            if (r_.value<std::uint8_t>("a root tile's active flag") > 1) r_.fail("a root tile's active flag is not 0 or 1");
        }
        // RootNode keeps its children in a map ordered by origin and reads
        // their buffers in that order: the file's order must be it.
        std::array<std::int32_t, 3> last{};
        for (std::uint32_t i = 0; i < children; ++i) {
            const auto o = origin("a root child");
            if (i > 0 && !(last < o)) r_.fail("the root's children are not in increasing order of origin");
            last = o;
            internal(5, 4);
        }
        for (std::uint64_t active : leaf_active_) {  // LeafNode::readBuffers
            r_.skip(64, "a leaf's value mask");
            skip_compressed_values(r_, t_, 512, active);
        }
        return leaf_active_.size();
    }

private:
    std::array<std::int32_t, 3> origin(const char* what) {
        std::array<std::int32_t, 3> o;
        r_.read(o.data(), 12, what);
        for (std::int32_t c : o)
            if (c % 4096 != 0) r_.fail(std::string(what) + "'s origin is not a multiple of 4096");
        return o;
    }

    /// InternalNode::readTopology (format >= 222) of a node of 2^(3 log2)
    /// entries whose children have `child_log2`, or are leaves when it is 3.
    void internal(int log2, int child_log2) {
        const std::uint64_t entries = std::uint64_t(1) << (3 * log2);
        std::vector<std::uint64_t> child_mask, value_mask;
        read_mask(r_, child_mask, entries, "a node's child mask");
        const std::uint64_t active = read_mask(r_, value_mask, entries, "a node's value mask");
        skip_compressed_values(r_, t_, entries, active);
        for (std::uint64_t w = 0; w < child_mask.size(); ++w)
            for (std::uint64_t bits = child_mask[w]; bits; bits &= bits - 1) {
                if (child_log2 == 3) {
                    std::vector<std::uint64_t> leaf_mask;
                    leaf_active_.push_back(read_mask(r_, leaf_mask, 512, "a leaf's value mask"));
                } else {
                    internal(child_log2, 3);
                }
            }
    }

    Reader& r_;
    const TreeLayout& t_;
    std::vector<std::uint64_t> leaf_active_;
};

struct DelayedLoad {
    bool present = false;
    std::uint32_t count = 0;  ///< leaves it describes
};

/// io::DelayedLoadMetadata::readValue: a per-leaf flag array and a per-leaf
/// size array, each raw or as a blosc chunk; OpenVDB sizes both by `count`
/// before it reads the topology, so `count` must be the tree's leaves.
DelayedLoad skip_delayed_load(Reader& r, std::uint32_t declared) {
    const std::uint64_t start = r.position();
    DelayedLoad d;
    d.present = declared != 0;
    if (declared == 0) return d;
    d.count = r.value<std::uint32_t>("the delayed-load leaf count");
    for (int array = 0; array < 2; ++array) {
        const std::uint64_t element = array == 0 ? 1 : 8;
        const auto bytes = r.value<std::uint32_t>("a delayed-load array's size");
        if (array == 1 && bytes == 0xFFFFFFFFu) break;
        if (bytes > 0) {
            r.need(bytes, "a delayed-load array");
            check_blosc_header(r, bytes, d.count * element, /*padded=*/true);
        } else {
            r.skip(d.count * element, "a delayed-load array");
        }
    }
    const std::uint64_t used = r.position() - start;
    if (used < declared) r.skip(declared - used, "the delayed-load metadata");
    return d;
}

/// MetaMap::readMeta: a u32 count, then name, type name, u32 size, value.
DelayedLoad skip_metadata(Reader& r, const char* what) {
    const auto count = r.value<std::uint32_t>(what);
    r.need(std::uint64_t(count) * 12, what);
    DelayedLoad delayed;
    for (std::uint32_t i = 0; i < count; ++i) {
        const std::string name = r.string("a metadata name");
        const std::string type = r.string("a metadata type name");
        const auto size = r.value<std::uint32_t>("a metadata size");
        if (type == openvdb::io::DelayedLoadMetadata::staticTypeName()) {
            delayed = skip_delayed_load(r, size);
        } else if (type == openvdb::StringMetadata::staticTypeName() || !openvdb::Metadata::isRegisteredType(type)) {
            r.skip(size, "a metadata value");  // read by its size (UnknownMetadata keeps the bytes)
        } else {
            // TypedMetadata<T> reads sizeof(T) bytes whatever the size says.
            const auto expected = openvdb::Metadata::createMetadata(type)->size();
            if (size != expected)
                r.fail("metadata '" + printable(name) + "' of type " + printable(type) + " is " + std::to_string(size) + " bytes, not " +
                       std::to_string(expected));
            r.skip(size, "a metadata value");
        }
    }
    return delayed;
}

/// math::Transform::read: a map type name and the map's doubles.
void skip_transform(Reader& r) {
    const std::string map = r.string("the transform's map type");
    static const std::pair<const char*, std::uint64_t> kMaps[] = {
        {"AffineMap", 128},      {"UnitaryMap", 128},        {"ScaleMap", 120},
        {"UniformScaleMap", 120}, {"TranslationMap", 24},    {"ScaleTranslateMap", 144},
        {"UniformScaleTranslateMap", 144}};
    for (const auto& [name, bytes] : kMaps)
        if (map == name) return r.skip(bytes, "the transform");
    r.fail("the transform's map '" + printable(map) + "' is not a linear map tetstream samples");
}

/// A grid type name is Tree_<value>_5_4_3 for the trees walked here.
bool layout_of(const std::string& type, bool half, TreeLayout& t) {
    static const std::tuple<const char*, std::uint64_t, std::uint64_t> kTypes[] = {
        {"Tree_float_5_4_3", 4, 2}, {"Tree_double_5_4_3", 8, 2}, {"Tree_vec3s_5_4_3", 12, 6},
        {"Tree_vec3d_5_4_3", 24, 6}};
    for (const auto& [name, bytes, half_bytes] : kTypes)
        if (type == name) {
            t.value_bytes = bytes;
            t.half_bytes = half_bytes;
            t.half = half;
            return true;
        }
    return false;
}

std::string value_type_of(const std::string& type) {
    const auto a = type.find('_'), b = type.find('_', a + 1);
    return a == std::string::npos ? type : type.substr(a + 1, b - a - 1);
}

/// io::Archive::readGrid: compression flags, metadata, transform, tree.
std::uint64_t walk_grid(Reader& r, TreeLayout t) {
    t.compression = r.value<std::uint32_t>("the grid's compression flags");
    if (t.compression & ~std::uint32_t(7)) r.fail("the grid's compression flags are " + std::to_string(t.compression));
    const DelayedLoad delayed = skip_metadata(r, "the grid's metadata count");
    skip_transform(r);
    const std::uint64_t leaves = TreeWalk(r, t).walk();
    if (delayed.present && delayed.count != leaves)
        r.fail("the delayed-load metadata describes " + std::to_string(delayed.count) + " leaves, the tree has " +
               std::to_string(leaves));
    return leaves;
}

std::vector<VdbGridEntry> check(std::istream& in, std::uint64_t size, const std::string& label) {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
    Reader r(in, size, label);
    // io::Archive::readHeader.
    if (size < 8 || r.value<std::int64_t>("the magic number") != kVdbMagic) r.fail("not an OpenVDB file (no VDB magic)");
    const auto format = r.value<std::uint32_t>("the format version");
    if (format < kOldestFormat || format > kNewestFormat)
        r.fail("format version " + std::to_string(format) + " (this reads " + std::to_string(kOldestFormat) + " to " +
               std::to_string(kNewestFormat) + ": re-save the file with a current OpenVDB)");
    r.skip(8, "the library version");
    const auto offsets = r.value<std::uint8_t>("the grid-offsets flag");
    if (offsets != 1)
        r.fail("written as a stream without grid offsets (flag " + std::to_string(offsets) +
               "): re-save it as a file");
    r.skip(36, "the file's UUID");
    skip_metadata(r, "the file's metadata count");
    // io::File::readGridDescriptors.
    const auto grids = r.value<std::int32_t>("the grid count");
    if (grids < 0) r.fail("the grid count is negative");
    std::vector<VdbGridEntry> entries;
    for (std::int32_t g = 0; g < grids; ++g) {
        r.set_grid("");
        VdbGridEntry e;
        const std::string unique = r.string("a grid name");
        e.name = unique.substr(0, unique.find('\x1e'));  // GridDescriptor::stripSuffix
        r.set_grid(e.name);
        std::string type = r.string("the grid type");
        constexpr std::string_view kHalf = "_HalfFloat";
        if (type.size() > kHalf.size() && type.compare(type.size() - kHalf.size(), kHalf.size(), kHalf) == 0) {
            e.half_float = true;
            type.resize(type.size() - kHalf.size());
        }
        if (!openvdb::GridBase::isRegistered(type)) r.fail("grid type '" + printable(type) + "' is not one OpenVDB knows");
        const std::string parent = r.string("the instance parent's name");
        std::int64_t pos[3];
        r.read(pos, sizeof pos, "the grid's offsets");
        const std::uint64_t here = r.position(), file_end = size;
        if (pos[0] < std::int64_t(here) || pos[1] < pos[0] || pos[2] < pos[1] || std::uint64_t(pos[2]) > file_end)
            r.fail("the grid's offsets " + std::to_string(pos[0]) + ", " + std::to_string(pos[1]) + ", " +
                   std::to_string(pos[2]) + " do not lie in order within the file's " + std::to_string(size) +
                   " bytes (truncated or damaged)");
        e.value_type = value_type_of(type);
        TreeLayout layout{};
        e.supported = layout_of(type, e.half_float, layout);
        if (e.supported) {
            if (!parent.empty()) r.fail("shares the tree of grid '" + printable(parent) + "' (an instance): not supported");
            r.seek(std::uint64_t(pos[0]), "the grid");
            r.limit(std::uint64_t(pos[2]));
            e.leaves = walk_grid(r, layout);
            r.limit(size);
        }
        r.seek(std::uint64_t(pos[2]), "the next grid");  // GridDescriptor::seekToEnd
        entries.push_back(std::move(e));
    }
    return entries;
}

}  // namespace

std::vector<VdbGridEntry> check_vdb_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) throw GridError(path + ": cannot open");
    const auto size = static_cast<std::uint64_t>(in.tellg());
    in.seekg(0);
    return check(in, size, path);
}

std::vector<VdbGridEntry> check_vdb_bytes(std::string_view bytes, const std::string& label) {
    std::istringstream in{std::string(bytes)};
    return check(in, bytes.size(), label);
}

}  // namespace tetstream
