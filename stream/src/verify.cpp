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
// the same, to the bit, on any number of threads.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <set>
#include <sstream>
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

namespace tetstream {
namespace {

using detail::sort3;

/// Radius ratios in bins of equal width in log scale, 1/128 of an octave
/// (0.8 %) apart, down to 1e-20: the worst exactly, percentiles to within a
/// bin. A bin is the top bits of the ratio's IEEE representation, which
/// orders positive doubles and spaces its exponent logarithmically: no
/// log() a leaf.
class RadiusRatioHistogram {
public:
    void add(double q) {
        worst_ = std::min(worst_, q);
        ++count_;
        // 1e-20, 0 and NaN (a flat leaf) go to the last bin; a ratio a
        // rounding above 1 to the first.
        std::size_t bin = kBins - 1;
        if (q > 1e-20) bin = q >= 1.0 ? 0 : std::min<std::size_t>(kBins - 1, (kOne - bits(q)) >> kShift);
        ++bins_[bin];
    }
    /// Empty again, its bins kept (a pipeline slot's: no allocation a chunk).
    void clear() {
        std::fill(bins_.begin(), bins_.end(), 0);
        worst_ = 1.0;
        count_ = 0;
    }
    /// Adds another histogram's leaves (a thread's, a chunk's).
    void merge(const RadiusRatioHistogram& other) {
        for (std::size_t b = 0; b < kBins; ++b)
            bins_[b] += other.bins_[b];
        worst_ = std::min(worst_, other.worst_);
        count_ += other.count_;
    }
    double worst() const { return count_ ? worst_ : 0.0; }
    /// The ratio below which a fraction p of the leaves lie (upper edge of its bin).
    double percentile(double p) const {
        const auto want = static_cast<std::uint64_t>(std::ceil(p * double(count_)));
        std::uint64_t seen = 0;
        for (std::size_t b = kBins; b-- > 0;) {
            seen += bins_[b];
            if (seen >= std::max<std::uint64_t>(want, 1)) return std::bit_cast<double>(kOne - (std::uint64_t(b) << kShift));
        }
        return 1.0;
    }

private:
    static std::uint64_t bits(double q) { return std::bit_cast<std::uint64_t>(q); }
    static constexpr std::uint64_t kOne = 0x3FF0000000000000ULL;  // 1.0
    static constexpr int kShift = 52 - 7;                          // 2^7 bins an octave
    static constexpr std::size_t kBins = 67 * 128;                 // 2^-67 < 1e-20
    std::vector<std::uint64_t> bins_ = std::vector<std::uint64_t>(kBins, 0);
    double worst_ = 1.0;
    std::uint64_t count_ = 0;
};

/// Coverage of the input by the leaves: the leaves of each input
/// tetrahedron (their source chunk and origin) must add up to its volume.
/// Leaves come in canonical order, so their source chunks never decrease:
/// one input chunk's volumes are held at a time.
class Coverage {
public:
    Coverage(TetsReader& input, std::uint64_t first, std::uint64_t end, double tolerance,
             const std::function<void(const std::string&)>& report)
        : input_(input),
          first_(first),
          end_(std::min(end, input.chunk_count())),
          tolerance_(tolerance),
          report_(report),
          seen_(input.chunk_count(), false) {}

    /// Leaves of total volume v from input chunk `source`, tetrahedron `origin`.
    void add(std::uint64_t source, std::uint32_t origin, const CompensatedSum& v, std::uint64_t leaf_chunk) {
        if (source != current_) start(source, leaf_chunk);
        if (!valid_) return;
        if (origin >= want_.size()) {
            report_(input_.path() + ": leaves of chunk " + std::to_string(leaf_chunk) + " name tetrahedron " +
                    std::to_string(origin) + " of input chunk " + std::to_string(source) + ", which has " +
                    std::to_string(want_.size()) + ": not the input they were refined from");
            valid_ = false;
            return;
        }
        got_[origin].add(v);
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
    }
    std::uint64_t covered() const { return covered_; }
    std::uint64_t first() const { return first_; }
    std::uint64_t end() const { return end_; }

private:
    std::string range() const { return std::to_string(first_) + ":" + std::to_string(end_); }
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
        seen_[source] = true;
        valid_ = true;
    }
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

    TetsReader& input_;
    std::uint64_t first_, end_;
    double tolerance_;
    std::function<void(const std::string&)> report_;
    std::vector<bool> seen_;
    std::uint64_t current_ = ~std::uint64_t(0);
    bool valid_ = false;
    ChunkData chunk_;
    std::vector<double> want_;
    std::vector<CompensatedSum> got_;
    std::uint64_t covered_ = 0, missing_ = 0;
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
};

/// The errors one check of a chunk found: the first max_reported, and how many.
struct ChunkErrors {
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
};

/// What the checks of one leaf chunk that need nothing but the chunk found:
/// a pipeline slot (chunk_pipeline.h), its buffers reused from chunk to
/// chunk. The three checks (vertex keys, leaves, faces) each write their
/// own members, so that they can run at once on a large chunk.
struct LeafChunkCheck {
    std::vector<VertexKey> keys;
    ChunkErrors key_errors;

    ChunkErrors leaf_errors;
    std::uint64_t inverted = 0;
    CompensatedSum volume;
    RadiusRatioHistogram quality;
    std::vector<OriginVolume> origins;

    FaceMatchScratch scratch;
    ChunkErrors face_errors;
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

/// The radius ratio 3 r_in / r_circ of radius_ratio (geometry.h), from the
/// six-volume the caller has: 12 V6^2 / (S sqrt(P)), S the sum of the face
/// normals' lengths (twice the area), P Heron's product of the opposite
/// edges' length products. Nine square roots where radius_ratio takes
/// eleven and its own determinant, which on the cheapest refinements is a
/// fifth of verify's work; equal to it within roundings (only the histogram
/// reads it). P is taken as two factors under two roots, each the fourth
/// power of a length, so that no product leaves the doubles' range for any
/// coordinates kLargestCoordinate allows.
double leaf_radius_ratio(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, double six_volume) {
    six_volume = std::fabs(six_volume);
    if (six_volume == 0.0) return 0.0;
    const Vec3 u = sub(b, a), v = sub(c, a), w = sub(d, a), x = sub(c, b), y = sub(d, b), z = sub(d, c);
    const double normals = norm(cross(u, v)) + norm(cross(u, w)) + norm(cross(v, w)) + norm(cross(x, y));
    const double p = std::sqrt(dot(u, u) * dot(z, z));
    const double q = std::sqrt(dot(v, v) * dot(y, y));
    const double r = std::sqrt(dot(w, w) * dot(x, x));
    const double heron = std::sqrt(std::fmax(0.0, (p + q + r) * (p + q - r))) *
                         std::sqrt(std::fmax(0.0, (p - q + r) * (-p + q + r)));
    return 12.0 * (six_volume / normals) * (six_volume / heron);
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
        if (check.origins.empty() || check.origins.back().origin != tet.origin)
            check.origins.push_back({tet.origin, {}});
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
    TETSTREAM_HANDOFF_RELEASE(&check);
    tbb::parallel_invoke(task([&] { collect_open_faces(k, c, check, where, max); }),
                         task([&] { check_leaves(c, check, where, max); }),
                         task([&] { check_vertex_keys(c, check, where, max); }));
    TETSTREAM_HANDOFF_ACQUIRE(&check);
}

/// The in-order half: the chunks' findings added up, their open faces
/// matched across chunks in a map that holds only the faces still waiting
/// for a twin, their leaves' volumes added to the coverage of the input.
class LeafCollector {
public:
    LeafCollector(const VerifyOptions& o, VerifyReport& r, Coverage* coverage,
                  const std::function<void(const std::string&)>& report)
        : o_(o), r_(r), coverage_(coverage), report_(report) {}

    void add(std::uint64_t k, std::uint64_t source_chunk, std::uint64_t tets, const LeafChunkCheck& check) {
        for (const ChunkErrors* errors : {&check.key_errors, &check.leaf_errors, &check.face_errors}) {
            for (const std::string& e : errors->first)
                report_(e);
            if (errors->count > errors->first.size()) {
                r_.ok = false;
                r_.errors_total += errors->count - errors->first.size();
            }
        }
        r_.inverted += check.inverted;
        r_.interior_faces += check.interior;
        r_.leaves += tets;
        volume_.add(check.volume);
        quality_.merge(check.quality);
        if (coverage_)
            for (const OriginVolume& o : check.origins)
                coverage_->add(source_chunk, o.origin, o.volume, k);
        for (const auto& [key, face] : check.open)
            match(key, face);
        r_.peak_open_faces = std::max<std::uint64_t>(r_.peak_open_faces, open_.size());
    }
    std::unordered_map<FaceKey, OpenFace, FaceKeyHash>& open() { return open_; }
    const CompensatedSum& volume() const { return volume_; }
    const RadiusRatioHistogram& quality() const { return quality_; }

private:
    void match(const FaceKey& key, const OpenFace& face) {
        auto [it, inserted] = open_.try_emplace(key, face);
        if (inserted) return;
        if (!same_corners(face.corner, it->second.corner))
            report_(describe_face(o_.input, face) + " and " + describe_face(o_.input, it->second) +
                    " name the same vertex keys at different points: two vertices share a key");
        else if (it->second.odd == face.odd)
            report_(describe_face(o_.input, face) + " meets " + describe_face(o_.input, it->second) +
                    " on the same side");
        else
            ++r_.interior_faces;
        open_.erase(it);
    }

    const VerifyOptions& o_;
    VerifyReport& r_;
    Coverage* coverage_;
    const std::function<void(const std::string&)>& report_;
    std::unordered_map<FaceKey, OpenFace, FaceKeyHash> open_;
    CompensatedSum volume_;
    RadiusRatioHistogram quality_;
};

}  // namespace

VerifyReport verify_mesh(const VerifyOptions& o) {
    VerifyReport r;
    const std::function<void(const std::string&)> report = [&](const std::string& msg) {
        r.ok = false;
        ++r.errors_total;
        if (r.errors.size() < o.max_reported) r.errors.push_back(msg);
    };
    TetsReader leaves(o.input);
    std::unique_ptr<TetsReader> input;
    std::unique_ptr<Coverage> coverage;
    if (!o.reference.empty()) {
        input = std::make_unique<TetsReader>(o.reference);
        if (o.first_chunk >= input->chunk_count() || o.end_chunk <= o.first_chunk)
            throw SettingError(o.reference + ": chunk range " + std::to_string(o.first_chunk) + ":" +
                                        std::to_string(std::min(o.end_chunk, input->chunk_count())) +
                                        " is empty (the input has " + std::to_string(input->chunk_count()) +
                                        " chunks)");
        coverage = std::make_unique<Coverage>(*input, o.first_chunk, o.end_chunk, o.volume_tolerance, report);
    }
    LeafCollector collector(o, r, coverage.get(), report);
    r.threads = pipeline_threads(o.threads);
    ProgressThrottle progress(o.progress, "verify", leaves.chunk_count());
    for_each_chunk<LeafChunkCheck>(
        leaves, 0, leaves.chunk_count(), ChunkPipelineSettings{o.threads},
        [&](std::uint64_t k, const ChunkData& c, LeafChunkCheck& check) { check_leaf_chunk(k, c, check, o); },
        [&](std::uint64_t k, const ChunkData& c, const LeafChunkCheck& check) {
            collector.add(k, c.source_chunk, c.tets.size(), check);
            progress.advance(1, 0);
        });
    progress.finish(0);
    const auto& open = collector.open();
    r.volume = collector.volume().value();
    r.worst_radius_ratio = collector.quality().worst();
    r.radius_ratio_p1 = collector.quality().percentile(0.01);
    r.boundary_faces = open.size();
    CompensatedSum area;
    for (const auto& [key, face] : open) {
        area.add(face.area);
        if (face.origin_face == kInteriorFace)
            report(describe_face(o.input, face) +
                   " has no twin but lies inside its origin tetrahedron: a crack (non-conforming leaves)");
    }
    r.boundary_area = area.value();
    // Coordinates in range (the reader's check) keep both finite; a sum
    // that is not is an error, never a figure printed beside "OK".
    if (!std::isfinite(r.volume) || !std::isfinite(r.boundary_area))
        report(o.input + ": the leaves' volume or boundary area is not a finite number");
    if (o.reference.empty()) return r;

    ChunkData c;
    FaceMatchScratch scratch;
    // Against the input: its boundary (over the chunks the leaves came from),
    // each leaf boundary face on an input boundary face, areas and volume.
    r.checked_against_reference = true;
    coverage->finish();
    r.covered_first = coverage->first();
    r.covered_end = coverage->end();
    r.covered_tets = coverage->covered();
    TetsReader& in = *input;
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
    for (const auto& [key, face] : open)
        if (face.origin_face != kInteriorFace) by_source[face.source_chunk].push_back(&face);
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
    return r;
}

}  // namespace tetstream
