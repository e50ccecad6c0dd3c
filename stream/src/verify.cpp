// tetstream verify: out-of-core conformity of a leaf file; see mesh_jobs.h.
//
// Faces are matched in two levels. Inside a chunk, by chunk-local vertex
// indices (face_matching.h; vertices are unique per chunk, checked here).
// A face left unmatched in its chunk lies on the chunk's boundary; it goes,
// keyed by its three canonical vertex keys, into a map of open faces where
// it waits for its twin from another chunk. What is left at the end is the
// boundary of the leaf mesh. Everything that needs only its chunk runs on
// every core (check_leaf_chunk, in chunk_pipeline.h's parallel stage); the
// open-face map, the coverage of the input and the sums take the chunks'
// findings in file order on one thread (LeafCollector), so the report is
// the same, to the bit, on any number of threads. A run is one share of
// the chunks and its merge (verify_shares.h): what a share leaves open (its
// waiting faces, chunk volumes, histogram, the leaves of its end input
// chunks) is what the shares of an MPI job send to rank 0.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <tuple>
#include <type_traits>
#include <unordered_map>

#include <tbb/parallel_invoke.h>

#include "tetstream/stream/chunk_pipeline.h"
#include "tetstream/stream/detail/tsan_handoff.h"
#include "tetstream/stream/face_matching.h"
#include "tetstream/stream/progress.h"
#include "tetstream/core/compensated_sum.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/topology.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/verify_shares.h"
#include "tetstream/stream/work_blocks.h"
#include "radius_ratio_histogram.h"

namespace tetstream {
namespace {

using detail::leaf_radius_ratio;
using detail::RadiusRatioHistogram;

/// A share's bytes (verify_shares.h): fields copied as the host lays them
/// out, for another process of the same build.
class ByteSink {
public:
    explicit ByteSink(std::vector<unsigned char>& out) : out_(out) {}
    template <class T>
    void put(const T& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        const auto* p = reinterpret_cast<const unsigned char*>(&v);
        out_.insert(out_.end(), p, p + sizeof v);
    }
    template <class T>
    void put_all(const std::vector<T>& v) {
        put(std::uint64_t(v.size()));
        for (const T& x : v)
            put(x);
    }
    void put_text(const std::string& s) {
        put(std::uint64_t(s.size()));
        out_.insert(out_.end(), s.begin(), s.end());
    }

private:
    std::vector<unsigned char>& out_;
};

class ByteSource {
public:
    ByteSource(const unsigned char* data, std::size_t size, const std::string& origin)
        : p_(data), end_(data + size), origin_(origin) {}
    template <class T>
    T get() {
        static_assert(std::is_trivially_copyable_v<T>);
        T v;
        std::memcpy(&v, take(sizeof v), sizeof v);
        return v;
    }
    template <class T>
    void get_all(std::vector<T>& v) {
        const auto n = count(sizeof(T));
        v.resize(n);
        for (T& x : v)
            x = get<T>();
    }
    std::string get_text() {
        const auto n = count(1);
        const auto* p = reinterpret_cast<const char*>(take(n));
        return {p, p + n};
    }
    /// A count of items of `bytes` each, no more than the bytes left hold.
    std::uint64_t count(std::size_t bytes) {
        const auto n = get<std::uint64_t>();
        if (n > std::uint64_t(end_ - p_) / std::max<std::size_t>(bytes, 1)) fail();
        return n;
    }
    bool done() const { return p_ == end_; }
    [[noreturn]] void fail() const {
        throw FormatError(origin_ + ": not the bytes of a verify share of this build (cut short or damaged)");
    }

private:
    const unsigned char* take(std::size_t n) {
        if (n > std::size_t(end_ - p_)) fail();
        const unsigned char* p = p_;
        p_ += n;
        return p;
    }
    const unsigned char* p_;
    const unsigned char* end_;
    const std::string& origin_;
};

using detail::sort3;

/// The leaves of one origin tetrahedron in one leaf chunk, as the coverage
/// takes them: their volume, and a tagged file's origin entry.
struct CoverageRun {
    std::uint64_t source;
    std::uint32_t origin;
    CompensatedSum volume;
    std::uint64_t leaf_chunk;
    OriginTags tags;
    bool tagged;
};

/// "element E, region R, faces a b c d" (and the twins and the cell
/// values, where any).
std::string describe_tags(const OriginTags& t) {
    std::string text = "element ";
    text += std::to_string(t.element);
    text += ", region ";
    text += std::to_string(t.region);
    text += ", faces";
    for (const std::uint32_t f : t.faces) {
        text += ' ';
        text += std::to_string(f);
    }
    if (t.twins) {
        text += " (shared: mask ";
        text += std::to_string(t.twins);
        text += ')';
    }
    if (std::any_of(t.cells.begin(), t.cells.end(), [](double v) { return v != 0; })) {
        text += ", cell values";
        for (const double v : t.cells) {
            char value[32];
            std::snprintf(value, sizeof value, " %.17g", v);
            text += value;
        }
    }
    return text;
}

/// Coverage of the input by the leaves: the leaves of each input
/// tetrahedron (their source chunk and origin) must add up to its volume,
/// and a tagged input's leaves must carry its tags (their origin entry is
/// the input tetrahedron's own: element, region and face tags). Leaves
/// come in canonical order, so their source chunks never decrease: one
/// input chunk's volumes are held at a time.
class Coverage {
public:
    Coverage(TetsReader& input, std::uint64_t first, std::uint64_t end, double tolerance,
             const std::function<void(const std::string&)>& report)
        : input_(input),
          first_(first),
          end_(std::min(end, input.chunk_count())),
          tolerance_(tolerance),
          report_(report),
          seen_(input.chunk_count(), 0) {}

    /// Leaves of total volume run.volume from input chunk run.source,
    /// tetrahedron run.origin.
    void add(const CoverageRun& run) {
        const std::uint64_t source = run.source, leaf_chunk = run.leaf_chunk;
        const std::uint32_t origin = run.origin;
        if (source != current_) start(source, leaf_chunk);
        if (!valid_) return;
        if (origin >= want_.size()) {
            report_(input_.path() + ": leaves of chunk " + std::to_string(leaf_chunk) + " name tetrahedron " +
                    std::to_string(origin) + " of input chunk " + std::to_string(source) + ", which has " +
                    std::to_string(want_.size()) + ": not the input they were refined from");
            valid_ = false;
            return;
        }
        got_[origin].add(run.volume);
        check_tags(run);
    }

    /// Checks the input chunk begun last (a share's last chunk it holds whole).
    void close() {
        if (!valid_) return;
        valid_ = false;
        int bad = 0;
        for (std::size_t t = 0; t < want_.size(); ++t) {
            const double got = got_[t].value();
            if (std::fabs(got - want_[t]) <= tolerance_ * std::fabs(want_[t])) {
                ++covered_;
                continue;
            }
            if (++bad > 3) continue;
            char text[200];
            std::snprintf(text, sizeof text, ": input chunk %llu, tetrahedron %zu: its leaves have volume %.17g, "
                          "it has %.17g",
                          static_cast<unsigned long long>(current_), t, got, want_[t]);
            report_(input_.path() + text);
        }
    }
    /// The input chunks another share's leaves covered (a flag a chunk).
    void mark_seen(const std::vector<std::uint8_t>& seen) {
        for (std::size_t k = 0; k < seen.size() && k < seen_.size(); ++k)
            seen_[k] |= seen[k];
    }
    /// Closes the last chunk and reports the chunks of the range no leaf covers.
    void finish() {
        close();
        for (std::uint64_t k = first_; k < end_; ++k)
            if (!seen_[k]) {
                if (++missing_ <= 3)
                    report_(input_.path() + ": input chunk " + std::to_string(k) +
                            " has no leaves: the leaves do not cover input chunks " + range() +
                            " (refined from a chunk range? verify against the same range)");
            }
        if (missing_ > 3)
            report_(input_.path() + ": ... " + std::to_string(missing_ - 3) + " more input chunks have no leaves");
        if (mistagged_ > 3)
            report_(input_.path() + ": ... " + std::to_string(mistagged_ - 3) +
                    " more input tetrahedra whose leaves have other tags");
    }
    std::uint64_t covered() const { return covered_; }
    const std::vector<std::uint8_t>& seen() const { return seen_; }
    std::uint64_t first() const { return first_; }
    std::uint64_t end() const { return end_; }

private:
    std::string range() const { return std::to_string(first_) + ":" + std::to_string(end_); }
    /// The run's tags against the input tetrahedron's (chunk_ is its chunk).
    void check_tags(const CoverageRun& run) {
        if (run.tagged != input_.header().tagged) {
            if (!tagging_reported_)
                report_(input_.path() +
                        (run.tagged ? " has no tags (format 2.0) and the leaves of chunk "
                                    : " is tagged (format 3.0) and the leaves of chunk ") +
                        std::to_string(run.leaf_chunk) +
                        (run.tagged ? " have tags: not the input they were refined from"
                                    : " have none: not the input they were refined from"));
            tagging_reported_ = true;
            return;
        }
        if (!run.tagged) return;
        const OriginTags want = tags_of(chunk_, run.origin);
        if (want == run.tags || ++mistagged_ > 3) return;
        report_(input_.path() + ": input chunk " + std::to_string(run.source) + ", tetrahedron " +
                std::to_string(run.origin) + " has " + describe_tags(want) + "; its leaves in leaf chunk " +
                std::to_string(run.leaf_chunk) + " have " + describe_tags(run.tags));
    }
    void start(std::uint64_t source, std::uint64_t leaf_chunk) {
        close();
        current_ = source;
        valid_ = false;
        if (source < first_ || source >= end_) {
            report_(input_.path() + ": leaf chunk " + std::to_string(leaf_chunk) + " comes from input chunk " +
                    std::to_string(source) + ", outside the input chunks checked, " + range() +
                    (source >= input_.chunk_count() ? " (the input has " + std::to_string(input_.chunk_count()) +
                                                          " chunks: is it the file the leaves were refined from?)"
                                                    : std::string()));
            return;
        }
        input_.read_chunk(source, chunk_);
        want_.resize(chunk_.tets.size());
        for (std::size_t t = 0; t < chunk_.tets.size(); ++t) {
            const TetRecord& r = chunk_.tets[t];
            want_[t] = signed_volume(chunk_.vertices[r.v[0]].position, chunk_.vertices[r.v[1]].position,
                                     chunk_.vertices[r.v[2]].position, chunk_.vertices[r.v[3]].position);
        }
        got_.assign(want_.size(), CompensatedSum{});
        seen_[source] = 1;
        valid_ = true;
    }

    TetsReader& input_;
    std::uint64_t first_, end_;
    double tolerance_;
    std::function<void(const std::string&)> report_;
    std::vector<std::uint8_t> seen_;
    std::uint64_t current_ = ~std::uint64_t(0);
    bool valid_ = false;
    ChunkData chunk_;
    std::vector<double> want_;
    std::vector<CompensatedSum> got_;
    std::uint64_t covered_ = 0, missing_ = 0, mistagged_ = 0;
    bool tagging_reported_ = false;
};

/// Twin faces name the same three keys; their corners must be the same
/// points too, or two vertices share a key (a collision, or a crafted file).
bool same_corners(std::array<Vec3, 3> a, std::array<Vec3, 3> b) {
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    return a == b;
}

struct FaceKey {
    std::array<VertexKey, 3> k;
    friend bool operator==(const FaceKey&, const FaceKey&) = default;
};
struct FaceKeyHash {
    std::size_t operator()(const FaceKey& f) const {
        return static_cast<std::size_t>(key_hash(f.k[0]) * 0x9e3779b97f4a7c15ULL ^
                                        key_hash(f.k[1]) * 0xc2b2ae3d27d4eb4fULL ^ key_hash(f.k[2]));
    }
};

struct OpenFace {
    bool odd;
    std::uint64_t chunk;
    std::uint32_t tet;
    std::uint8_t face;
    std::uint64_t source_chunk;
    std::uint32_t origin;
    std::uint8_t origin_face;  ///< 0..3, or kInteriorFace
    double area;
    std::array<Vec3, 3> corner;
};

std::string describe_face(const std::string& file, const OpenFace& f) {
    std::ostringstream s;
    s.precision(17);
    s << file << ": chunk " << f.chunk << ", leaf " << f.tet << ", face " << int(f.face) << " (";
    for (int i = 0; i < 3; ++i)
        s << (i ? ", " : "") << "[" << f.corner[i][0] << " " << f.corner[i][1] << " " << f.corner[i][2] << "]";
    s << ")";
    return s.str();
}

double face_area(const ChunkData& c, const TetRecord& t, int f) {
    return triangle_area(c.vertices[t.v[kTetFaceCorners[f][0]]].position,
                         c.vertices[t.v[kTetFaceCorners[f][1]]].position,
                         c.vertices[t.v[kTetFaceCorners[f][2]]].position);
}

FaceKey face_key(const ChunkData& c, const TetRecord& t, int f, bool* odd = nullptr) {
    FaceKey key{{c.vertices[t.v[kTetFaceCorners[f][0]]].key, c.vertices[t.v[kTetFaceCorners[f][1]]].key,
                 c.vertices[t.v[kTetFaceCorners[f][2]]].key}};
    const bool o = sort3(key.k, [](const VertexKey& a, const VertexKey& b) { return a < b; });
    if (odd) *odd = o;
    return key;
}

/// The leaves of one origin tetrahedron met in a row, and their volume.
struct OriginVolume {
    std::uint32_t origin;
    CompensatedSum volume;
    OriginTags tags;      ///< the leaves' origin entry (a tagged file's)
    bool tagged = false;  ///< the chunk has origin entries
};

/// The errors a check found (a chunk's, a share's): the first max_reported, and how many.
struct ErrorList {
    std::vector<std::string> first;
    std::uint64_t count = 0;

    void clear() {
        first.clear();
        count = 0;
    }
    void report(std::size_t max_reported, std::string message) {
        if (first.size() < max_reported) first.push_back(std::move(message));
        ++count;
    }
    /// Another list's errors after these (a chunk's check's in its share, a share's in the report).
    void append(std::size_t max_reported, const ErrorList& other) {
        for (const std::string& e : other.first)
            report(max_reported, e);
        count += other.count - other.first.size();
    }
};

/// What the checks of one leaf chunk that need nothing but the chunk found:
/// a pipeline slot (chunk_pipeline.h), its buffers reused from chunk to
/// chunk. The three checks (vertex keys, leaves, faces) each write their
/// own members, so that they can run at once on a large chunk.
struct LeafChunkCheck {
    std::vector<VertexKey> keys;
    ErrorList key_errors;

    ErrorList leaf_errors;
    std::uint64_t inverted = 0;
    CompensatedSum volume;
    RadiusRatioHistogram quality;
    std::vector<OriginVolume> origins;

    FaceMatchScratch scratch;
    ErrorList face_errors;
    std::uint64_t interior = 0;
    std::vector<std::pair<FaceKey, OpenFace>> open;  ///< faces no leaf of the chunk shares

    void reset() {
        key_errors.clear();
        leaf_errors.clear();
        face_errors.clear();
        inverted = interior = 0;
        volume = {};
        quality.clear();
        origins.clear();
        open.clear();
    }
};

void check_vertex_keys(const ChunkData& c, LeafChunkCheck& check, const std::string& where, std::size_t max) {
    // Vertices must be unique per chunk for the in-chunk matching.
    check.keys.clear();
    for (const Vertex& v : c.vertices)
        check.keys.push_back(v.key);
    std::sort(check.keys.begin(), check.keys.end());
    if (std::adjacent_find(check.keys.begin(), check.keys.end()) != check.keys.end())
        check.key_errors.report(max, where + " stores one vertex key twice");
}

/// Soundness, quality and volume of each leaf, and each origin's volume.
void check_leaves(const ChunkData& c, LeafChunkCheck& check, const std::string& where, std::size_t max) {
    for (std::uint32_t t = 0; t < c.tets.size(); ++t) {
        const TetRecord& tet = c.tets[t];
        const Vec3& p0 = c.vertices[tet.v[0]].position;
        const Vec3& p1 = c.vertices[tet.v[1]].position;
        const Vec3& p2 = c.vertices[tet.v[2]].position;
        const Vec3& p3 = c.vertices[tet.v[3]].position;
        const double six_volume = orient3d(p0, p1, p2, p3);
        const double v = six_volume / 6.0;
        if (!is_sound_tetrahedron(p0, p1, p2, p3)) {
            ++check.inverted;
            const double rel = relative_volume(p0, p1, p2, p3);
            char text[160];
            std::snprintf(text, sizeof text, " is %s (volume %.6g, relative volume %.3g, the floor is %.0e)",
                          rel < 0.0 ? "inverted" : "degenerate", v, rel, kDegenerateRelativeVolume);
            check.leaf_errors.report(max, where + ", leaf " + std::to_string(t) + text);
        }
        check.quality.add(leaf_radius_ratio(p0, p1, p2, p3, six_volume));
        check.volume.add(v);
        if (check.origins.empty() || check.origins.back().origin != tet.origin) {
            const OriginTags* tags = find_origin(c, tet.origin);
            check.origins.push_back({tet.origin, {}, tags ? *tags : OriginTags{}, tags != nullptr});
        }
        check.origins.back().volume.add(v);
    }
}

/// The faces no other leaf of the chunk holds, keyed for the cross-chunk map.
void collect_open_faces(std::uint64_t k, const ChunkData& c, LeafChunkCheck& check, const std::string& where,
                        std::size_t max) {
    match_chunk_faces(
        c, check.scratch,
        [&](std::uint32_t t, std::uint8_t f, bool) {
            const TetRecord& tet = c.tets[t];
            bool odd = false;
            const FaceKey key = face_key(c, tet, f, &odd);
            check.open.emplace_back(key, OpenFace{odd,
                                                  k,
                                                  t,
                                                  f,
                                                  c.source_chunk,
                                                  tet.origin,
                                                  static_cast<std::uint8_t>(tet.faces >> (4 * f) & 0xFu),
                                                  face_area(c, tet, f),
                                                  {c.vertices[tet.v[kTetFaceCorners[f][0]]].position,
                                                   c.vertices[tet.v[kTetFaceCorners[f][1]]].position,
                                                   c.vertices[tet.v[kTetFaceCorners[f][2]]].position}});
        },
        [&](const std::string& msg) { check.face_errors.report(max, where + ": " + msg); }, check.interior);
}

/// Leaves from which a chunk's three checks run at once. Chunks of refine's
/// output range from a few hundred leaves to a few hundred thousand; one of
/// the largest, checked on one thread, holds the in-order stage while the
/// other threads finish the chunks behind it and wait, their tokens spent.
constexpr std::size_t kConcurrentCheckLeaves = 8192;

/// The per-chunk half of verify: runs on any thread (chunk_pipeline.h).
void check_leaf_chunk(std::uint64_t k, const ChunkData& c, LeafChunkCheck& check, const VerifyOptions& o) {
    check.reset();
    const std::string where = o.input + ": chunk " + std::to_string(k);
    const std::size_t max = o.max_reported;
    if (c.tets.size() < kConcurrentCheckLeaves) {
        check_vertex_keys(c, check, where, max);
        check_leaves(c, check, where, max);
        collect_open_faces(k, c, check, where, max);
        return;
    }
    // Each task reads the chunk and writes its own members of the slot;
    // TBB's hand-offs are invisible to ThreadSanitizer (tsan_handoff.h).
    const auto task = [&](auto&& run) {
        return [&, run] {
            TETSTREAM_HANDOFF_ACQUIRE(&check);
            run();
            TETSTREAM_HANDOFF_RELEASE(&check);
        };
    };
    const auto faces = task([&] { collect_open_faces(k, c, check, where, max); });
    const auto leaves = task([&] { check_leaves(c, check, where, max); });
    const auto keys = task([&] { check_vertex_keys(c, check, where, max); });
    TETSTREAM_HANDOFF_RELEASE(&check);  // after the tasks are built: they are handed over too
    tbb::parallel_invoke(faces, leaves, keys);
    TETSTREAM_HANDOFF_ACQUIRE(&check);
}

/// The faces waiting for a twin from another chunk, by their vertex keys.
using OpenFaces = std::unordered_map<FaceKey, OpenFace, FaceKeyHash>;

/// Meets `face` with its twin in `open` (and takes both out) or leaves it
/// there to wait; a twin with other corners or on the same side is an error.
void match_open_face(OpenFaces& open, const FaceKey& key, const OpenFace& face, const std::string& file,
                     ErrorList& errors, std::size_t max, std::uint64_t& interior) {
    auto [it, inserted] = open.try_emplace(key, face);
    if (inserted) return;
    if (!same_corners(face.corner, it->second.corner))
        errors.report(max, describe_face(file, face) + " and " + describe_face(file, it->second) +
                               " name the same vertex keys at different points: two vertices share a key");
    else if (it->second.odd == face.odd)
        errors.report(max, describe_face(file, face) + " meets " + describe_face(file, it->second) +
                               " on the same side");
    else
        ++interior;
    open.erase(it);
}

/// A share's coverage: the input chunks whose leaves all lie in the share
/// are checked here; the leaves of its first input chunk and of its last,
/// which the shares before and after it may hold too, are kept as runs for
/// the merge (one input chunk's runs at most, besides the first's).
class ShareCoverage {
public:
    explicit ShareCoverage(Coverage& coverage) : coverage_(coverage) {}

    void add(const CoverageRun& run) {
        if (in_head_ && (head_.empty() || head_.front().source == run.source)) {
            head_.push_back(run);
            return;
        }
        in_head_ = false;
        if (!tail_.empty() && tail_.front().source != run.source) {
            for (const CoverageRun& r : tail_)
                coverage_.add(r);  // its leaves end before the share's
            tail_.clear();
        }
        tail_.push_back(run);
    }
    /// Closes the last input chunk checked here.
    void finish() { coverage_.close(); }
    std::vector<CoverageRun>& head() { return head_; }
    std::vector<CoverageRun>& tail() { return tail_; }

private:
    Coverage& coverage_;
    bool in_head_ = true;
    std::vector<CoverageRun> head_, tail_;
};

}  // namespace

struct VerifyShare::State {
    std::uint64_t first = 0, end = 0;  ///< leaf chunks
    std::uint64_t file_chunks = 0;     ///< the leaf file's, for the merge's check that the shares cover it
    ErrorList errors;
    std::uint64_t leaves = 0, inverted = 0, interior = 0, peak_open = 0, covered = 0;
    std::vector<CompensatedSum> volumes;  ///< each chunk's, in order: added up as one run adds them
    RadiusRatioHistogram quality;
    std::vector<std::pair<FaceKey, OpenFace>> open;  ///< still waiting, by chunk, leaf and face
    std::vector<CoverageRun> head, tail;             ///< the runs of the first and last input chunk
    std::vector<std::uint8_t> seen;                  ///< the input chunks checked in the share

    void write(ByteSink& out) const;
    void read(ByteSource& in);
};

namespace {

/// The in-order half of a share: the chunks' findings added up, their open
/// faces matched across chunks in a map that holds only the faces still
/// waiting for a twin, their leaves' volumes given to the coverage.
class LeafCollector {
public:
    LeafCollector(const VerifyOptions& o, VerifyShare::State& share, ShareCoverage* coverage)
        : o_(o), share_(share), coverage_(coverage) {}

    void add(std::uint64_t k, std::uint64_t source_chunk, std::uint64_t tets, const LeafChunkCheck& check) {
        for (const ErrorList* errors : {&check.key_errors, &check.leaf_errors, &check.face_errors})
            share_.errors.append(o_.max_reported, *errors);
        share_.inverted += check.inverted;
        share_.interior += check.interior;
        share_.leaves += tets;
        share_.volumes.push_back(check.volume);
        share_.quality.merge(check.quality);
        if (coverage_)
            for (const OriginVolume& o : check.origins)
                coverage_->add({source_chunk, o.origin, o.volume, k, o.tags, o.tagged});
        for (const auto& [key, face] : check.open)
            match_open_face(open_, key, face, o_.input, share_.errors, o_.max_reported, share_.interior);
        share_.peak_open = std::max<std::uint64_t>(share_.peak_open, open_.size());
    }
    /// The faces left waiting, in an order that is a function of them alone.
    void finish() {
        share_.open.assign(open_.begin(), open_.end());
        std::sort(share_.open.begin(), share_.open.end(),
                  [](const auto& a, const auto& b) { return before(a.second, b.second); });
    }
    static bool before(const OpenFace& a, const OpenFace& b) {
        return std::tie(a.chunk, a.tet, a.face) < std::tie(b.chunk, b.tet, b.face);
    }

private:
    const VerifyOptions& o_;
    VerifyShare::State& share_;
    ShareCoverage* coverage_;
    OpenFaces open_;
};

/// The reference (--input) of a verify, its chunk range checked.
std::unique_ptr<TetsReader> open_reference(const VerifyOptions& o) {
    auto input = std::make_unique<TetsReader>(o.reference);
    if (o.first_chunk >= input->chunk_count() || o.end_chunk <= o.first_chunk)
        throw SettingError(o.reference + ": chunk range " + std::to_string(o.first_chunk) + ":" +
                           std::to_string(std::min(o.end_chunk, input->chunk_count())) + " is empty (the input has " +
                           std::to_string(input->chunk_count()) + " chunks)");
    return input;
}

using Report = std::function<void(const std::string&)>;

/// Against the input: its boundary over the chunks checked, each leaf
/// boundary face on an input boundary face, areas and volume.
void check_against_reference(const VerifyOptions& o, TetsReader& in, const std::vector<const OpenFace*>& boundary,
                             VerifyReport& r, const Report& report);

/// The coverage of the input: the runs the shares left replayed in order,
/// beside what each checked itself.
void merge_coverage(const VerifyOptions& o, TetsReader& in, const std::vector<VerifyShare::State*>& shares,
                    VerifyReport& r, const Report& report) {
    Coverage coverage(in, o.first_chunk, o.end_chunk, o.volume_tolerance, report);
    std::uint64_t covered = 0;
    for (const VerifyShare::State* s : shares) {
        for (const std::vector<CoverageRun>* runs : {&s->head, &s->tail})
            for (const CoverageRun& run : *runs)
                coverage.add(run);
        coverage.mark_seen(s->seen);
        covered += s->covered;
    }
    coverage.finish();
    r.checked_against_reference = true;
    r.covered_first = coverage.first();
    r.covered_end = coverage.end();
    r.covered_tets = covered + coverage.covered();
}

}  // namespace

VerifyShare::VerifyShare() : state_(std::make_unique<State>()) {}
VerifyShare::VerifyShare(std::unique_ptr<State> state) : state_(std::move(state)) {}
VerifyShare::VerifyShare(VerifyShare&&) noexcept = default;
VerifyShare& VerifyShare::operator=(VerifyShare&&) noexcept = default;
VerifyShare::~VerifyShare() = default;
std::uint64_t VerifyShare::first_chunk() const { return state_->first; }
std::uint64_t VerifyShare::end_chunk() const { return state_->end; }
std::uint64_t VerifyShare::leaves() const { return state_->leaves; }

/// Identifies a share's bytes and the layout of this build's fields.
constexpr std::uint64_t kShareMagic = 0x31726873'76737474ULL ^ (sizeof(OpenFace) << 8 | sizeof(FaceKey));

void VerifyShare::State::write(ByteSink& out) const {
    out.put(kShareMagic);
    out.put(first);
    out.put(end);
    out.put(file_chunks);
    out.put(std::uint64_t(errors.first.size()));
    for (const std::string& e : errors.first)
        out.put_text(e);
    for (std::uint64_t n : {errors.count, leaves, inverted, interior, peak_open, covered})
        out.put(n);
    out.put_all(volumes);
    quality.write(out);
    out.put(std::uint64_t(open.size()));
    for (const auto& [key, face] : open) {
        out.put(key);
        out.put(face);
    }
    out.put_all(head);
    out.put_all(tail);
    out.put_all(seen);
}

void VerifyShare::State::read(ByteSource& in) {
    if (in.get<std::uint64_t>() != kShareMagic) in.fail();
    first = in.get<std::uint64_t>();
    end = in.get<std::uint64_t>();
    file_chunks = in.get<std::uint64_t>();
    errors.first.resize(in.count(8));
    for (std::string& e : errors.first)
        e = in.get_text();
    for (std::uint64_t* n : {&errors.count, &leaves, &inverted, &interior, &peak_open, &covered})
        *n = in.get<std::uint64_t>();
    in.get_all(volumes);
    quality.read(in);
    open.resize(in.count(sizeof(FaceKey) + sizeof(OpenFace)));
    for (auto& [key, face] : open) {
        key = in.get<FaceKey>();
        face = in.get<OpenFace>();
    }
    in.get_all(head);
    in.get_all(tail);
    in.get_all(seen);
    if (!in.done() || first > end || end > file_chunks) in.fail();
}

std::vector<unsigned char> VerifyShare::bytes() const {
    std::vector<unsigned char> out;
    ByteSink sink(out);
    state_->write(sink);
    return out;
}

VerifyShare VerifyShare::from_bytes(const unsigned char* data, std::size_t size, const std::string& origin) {
    auto state = std::make_unique<State>();
    ByteSource source(data, size, origin);
    state->read(source);
    return VerifyShare(std::move(state));
}

std::pair<std::uint64_t, std::uint64_t> verify_share_chunks(const TetsReader& leaves, std::uint64_t i,
                                                            std::uint64_t n) {
    std::vector<std::uint64_t> tets;
    tets.reserve(leaves.index().size());
    for (const ChunkEntry& e : leaves.index())
        tets.push_back(e.tet_count);
    return contiguous_share(tets, i, n);
}

VerifyShare verify_share(const VerifyOptions& o, std::uint64_t first, std::uint64_t end) {
    auto share = std::make_unique<VerifyShare::State>();
    TetsReader leaves(o.input);
    share->file_chunks = leaves.chunk_count();
    share->end = std::min(end, leaves.chunk_count());
    share->first = std::min(first, share->end);
    const Report report = [&](const std::string& msg) { share->errors.report(o.max_reported, msg); };
    std::unique_ptr<TetsReader> input;
    std::unique_ptr<Coverage> coverage;
    std::unique_ptr<ShareCoverage> share_coverage;
    if (!o.reference.empty()) {
        input = open_reference(o);
        coverage = std::make_unique<Coverage>(*input, o.first_chunk, o.end_chunk, o.volume_tolerance, report);
        share_coverage = std::make_unique<ShareCoverage>(*coverage);
    }
    LeafCollector collector(o, *share, share_coverage.get());
    ProgressThrottle progress(o.progress, "verify", share->end - share->first);
    for_each_chunk<LeafChunkCheck>(
        leaves, share->first, share->end, ChunkPipelineSettings{o.threads},
        [&](std::uint64_t k, const ChunkData& c, LeafChunkCheck& check) { check_leaf_chunk(k, c, check, o); },
        [&](std::uint64_t k, const ChunkData& c, const LeafChunkCheck& check) {
            collector.add(k, c.source_chunk, c.tets.size(), check);
            progress.advance(1, 0);
        });
    progress.finish(0);
    collector.finish();
    if (share_coverage) {
        share_coverage->finish();
        share->head = std::move(share_coverage->head());
        share->tail = std::move(share_coverage->tail());
        share->seen = coverage->seen();
        share->covered = coverage->covered();
    }
    return VerifyShare(std::move(share));
}

VerifyReport merge_verify_shares(const VerifyOptions& o, const std::vector<VerifyShare>& shares) {
    VerifyReport r;
    r.threads = pipeline_threads(o.threads);
    ErrorList errors;
    const Report report = [&](const std::string& msg) { errors.report(o.max_reported, msg); };
    std::vector<VerifyShare::State*> states;
    std::uint64_t next = 0;
    const std::uint64_t file_chunks = shares.empty() ? 0 : shares.front().state_->file_chunks;
    for (const VerifyShare& share : shares) {
        if (share.state_->file_chunks != file_chunks)
            throw SettingError(o.input + ": shares of files of " + std::to_string(file_chunks) + " and " +
                               std::to_string(share.state_->file_chunks) + " chunks: not one file's shares");
        if (share.first_chunk() != next)
            throw SettingError(o.input + ": a share of chunks " + std::to_string(share.first_chunk()) + ":" +
                               std::to_string(share.end_chunk()) + " where chunk " + std::to_string(next) +
                               " was due: the shares do not follow one another");
        next = share.end_chunk();
        states.push_back(share.state_.get());
    }
    if (shares.empty() || next != file_chunks)
        throw SettingError(o.input + ": the shares end at chunk " + std::to_string(next) + " of " +
                           std::to_string(file_chunks));
    CompensatedSum volume;
    RadiusRatioHistogram quality;
    OpenFaces open;
    for (const VerifyShare::State* s : states) {
        errors.append(o.max_reported, s->errors);
        r.leaves += s->leaves;
        r.inverted += s->inverted;
        r.interior_faces += s->interior;
        for (const CompensatedSum& v : s->volumes)
            volume.add(v);
        quality.merge(s->quality);
        for (const auto& [key, face] : s->open)
            match_open_face(open, key, face, o.input, errors, o.max_reported, r.interior_faces);
        r.peak_open_faces = std::max<std::uint64_t>({r.peak_open_faces, s->peak_open, open.size()});
    }
    r.volume = volume.value();
    r.worst_radius_ratio = quality.worst();
    r.radius_ratio_p1 = quality.percentile(0.01);
    // The boundary in an order of its own (not the map's), so that its sums
    // are the same bits for any split into shares.
    std::vector<const OpenFace*> boundary;
    boundary.reserve(open.size());
    for (const auto& [key, face] : open)
        boundary.push_back(&face);
    std::sort(boundary.begin(), boundary.end(),
              [](const OpenFace* a, const OpenFace* b) { return LeafCollector::before(*a, *b); });
    r.boundary_faces = boundary.size();
    CompensatedSum area;
    for (const OpenFace* face : boundary) {
        area.add(face->area);
        if (face->origin_face == kInteriorFace)
            report(describe_face(o.input, *face) +
                   " has no twin but lies inside its origin tetrahedron: a crack (non-conforming leaves)");
    }
    r.boundary_area = area.value();
    // Coordinates in range (the reader's check) keep both finite; a sum
    // that is not is an error, never a figure printed beside "OK".
    if (!std::isfinite(r.volume) || !std::isfinite(r.boundary_area))
        report(o.input + ": the leaves' volume or boundary area is not a finite number");
    if (!o.reference.empty()) {
        const std::unique_ptr<TetsReader> input = open_reference(o);
        merge_coverage(o, *input, states, r, report);
        check_against_reference(o, *input, boundary, r, report);
    }
    r.errors = std::move(errors.first);
    r.errors_total = errors.count;
    r.ok = errors.count == 0;
    return r;
}

VerifyReport verify_mesh(const VerifyOptions& o) {
    std::vector<VerifyShare> one;
    one.push_back(verify_share(o, 0, ~std::uint64_t(0)));
    return merge_verify_shares(o, one);
}

namespace {

void check_against_reference(const VerifyOptions& o, TetsReader& in, const std::vector<const OpenFace*>& boundary,
                             VerifyReport& r, const Report& report) {
    ChunkData c;
    FaceMatchScratch scratch;
    struct InputFace {
        double area;
        CompensatedSum covered;
    };
    std::unordered_map<FaceKey, InputFace, FaceKeyHash> input_open;
    CompensatedSum input_volume;
    std::uint64_t input_interior = 0;
    // The input's boundary over the chunks checked: where the leaves' own
    // boundary must lie.
    for (std::uint64_t k = r.covered_first; k < r.covered_end; ++k) {
        in.read_chunk(k, c);
        for (const TetRecord& t : c.tets)
            input_volume.add(signed_volume(c.vertices[t.v[0]].position, c.vertices[t.v[1]].position,
                                           c.vertices[t.v[2]].position, c.vertices[t.v[3]].position));
        match_chunk_faces(
            c, scratch,
            [&](std::uint32_t t, std::uint8_t f, bool) {
                bool odd = false;
                const FaceKey key = face_key(c, c.tets[t], f, &odd);
                auto [it, inserted] = input_open.try_emplace(key, InputFace{face_area(c, c.tets[t], f), {}});
                if (!inserted) input_open.erase(it);
            },
            [&](const std::string& msg) {
                report(o.reference + ": chunk " + std::to_string(k) + ": " + msg + " (the input does not conform)");
            },
            input_interior);
    }
    r.reference_volume = input_volume.value();
    CompensatedSum input_area;
    for (const auto& [key, face] : input_open)
        input_area.add(face.area);
    r.reference_boundary_area = input_area.value();

    // Leaf boundary faces grouped by source chunk, so each input chunk is read once.
    std::map<std::uint64_t, std::vector<const OpenFace*>> by_source;
    for (const OpenFace* face : boundary)
        if (face->origin_face != kInteriorFace) by_source[face->source_chunk].push_back(face);
    for (const auto& [source, faces] : by_source) {
        if (source >= in.chunk_count()) {
            report(o.input + ": leaves name source chunk " + std::to_string(source) + " but " + o.reference + " has " +
                   std::to_string(in.chunk_count()) + " chunks: not the input they were refined from");
            continue;
        }
        in.read_chunk(source, c);
        for (const OpenFace* face : faces) {
            if (face->origin >= c.tets.size()) {
                report(describe_face(o.input, *face) + " names origin " + std::to_string(face->origin) + " of " +
                       std::to_string(c.tets.size()) + " in input chunk " + std::to_string(source) + " of " +
                       o.reference + ": the reference must be the file these leaves were refined from");
                continue;
            }
            const FaceKey key = face_key(c, c.tets[face->origin], face->origin_face);
            auto it = input_open.find(key);
            if (it == input_open.end())
                report(describe_face(o.input, *face) + " has no twin, but lies on a face of input chunk " +
                       std::to_string(source) + " tetrahedron " + std::to_string(face->origin) +
                       " that is interior to the input: a crack between input tetrahedra");
            else
                it->second.covered.add(face->area);
        }
    }
    for (const auto& [key, face] : input_open) {
        const double covered = face.covered.value();
        if (!(std::fabs(covered - face.area) <= 1e-9 * face.area)) {
            std::ostringstream s;
            s.precision(17);
            s << o.reference << ": input boundary face is covered by leaf faces of total area " << covered
              << " instead of " << face.area;
            report(s.str());
        }
    }
    if (!(std::fabs(r.volume - r.reference_volume) <= o.volume_tolerance * std::fabs(r.reference_volume))) {
        std::ostringstream s;
        s.precision(17);
        s << o.input << ": leaf volume " << r.volume << " differs from the input's " << r.reference_volume
          << " (relative " << std::fabs(r.volume - r.reference_volume) / std::fabs(r.reference_volume) << ")";
        report(s.str());
    }
}

}  // namespace

}  // namespace tetstream
