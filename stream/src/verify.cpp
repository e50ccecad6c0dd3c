// tetstream verify: out-of-core conformity of a leaf file; see mesh_jobs.h.
//
// Faces are matched in two levels. Inside a chunk, by chunk-local vertex
// indices in a flat table (vertices are unique per chunk, checked here).
// A face left unmatched in its chunk lies on the chunk's boundary; it goes,
// keyed by its three canonical vertex keys, into a map of open faces where
// it waits for its twin from another chunk. What is left at the end is the
// boundary of the leaf mesh.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

#include "face_matching.h"
#include "progress.h"
#include "tetstream/core/compensated_sum.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/topology.h"
#include "tetstream/stream/mesh_jobs.h"

namespace tetstream {
namespace {

using detail::match_chunk_faces;
using detail::sort3;

/// Radius ratios in bins of equal width in log scale (1 % apart, down to
/// 1e-20): the worst exactly, percentiles to within a bin.
class RadiusRatioHistogram {
public:
    void add(double q) {
        worst_ = std::min(worst_, q);
        ++count_;
        const double x = q > 1e-20 ? std::log(q) / kLogStep : -kBins;
        ++bins_[static_cast<std::size_t>(std::clamp<double>(-x, 0.0, kBins - 1))];
    }
    double worst() const { return count_ ? worst_ : 0.0; }
    /// The ratio below which a fraction p of the leaves lie (upper edge of its bin).
    double percentile(double p) const {
        const auto want = static_cast<std::uint64_t>(std::ceil(p * double(count_)));
        std::uint64_t seen = 0;
        for (std::size_t b = kBins; b-- > 0;) {
            seen += bins_[b];
            if (seen >= std::max<std::uint64_t>(want, 1)) return std::exp(-double(b) * kLogStep);
        }
        return 1.0;
    }

private:
    static constexpr double kLogStep = 0.01;
    static constexpr std::size_t kBins = 4606;  // ln(1e-20) / -0.01
    std::vector<std::uint64_t> bins_ = std::vector<std::uint64_t>(kBins, 0);
    double worst_ = 1.0;
    std::uint64_t count_ = 0;
};

struct FaceKey {
    std::array<VertexKey, 3> k;
    friend bool operator==(const FaceKey&, const FaceKey&) = default;
};
struct FaceKeyHash {
    std::size_t operator()(const FaceKey& f) const {
        return static_cast<std::size_t>(f.k[0].lo * 0x9e3779b97f4a7c15ULL ^ f.k[1].lo * 0xc2b2ae3d27d4eb4fULL ^
                                        f.k[2].lo ^ f.k[0].hi >> 17);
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

}  // namespace

VerifyReport verify_mesh(const VerifyOptions& o) {
    VerifyReport r;
    auto report = [&](const std::string& msg) {
        r.ok = false;
        ++r.errors_total;
        if (r.errors.size() < o.max_reported) r.errors.push_back(msg);
    };
    TetsReader leaves(o.input);
    std::unordered_map<FaceKey, OpenFace, FaceKeyHash> open;
    std::set<std::uint64_t> referenced;  // source chunks the leaves name (not trusted to be small)
    ChunkData c;
    CompensatedSum volume;
    RadiusRatioHistogram quality;
    ProgressReporter progress(o.progress, "verify", leaves.chunk_count());
    for (std::uint64_t k = 0; k < leaves.chunk_count(); ++k) {
        leaves.read_chunk(k, c);
        referenced.insert(c.source_chunk);
        // Vertices must be unique per chunk for the in-chunk matching.
        {
            std::vector<VertexKey> keys;
            keys.reserve(c.vertices.size());
            for (const Vertex& v : c.vertices)
                keys.push_back(v.key);
            std::sort(keys.begin(), keys.end());
            if (std::adjacent_find(keys.begin(), keys.end()) != keys.end())
                report(o.input + ": chunk " + std::to_string(k) + " stores one vertex key twice");
        }
        for (std::uint32_t t = 0; t < c.tets.size(); ++t) {
            const TetRecord& tet = c.tets[t];
            const Vec3& p0 = c.vertices[tet.v[0]].position;
            const Vec3& p1 = c.vertices[tet.v[1]].position;
            const Vec3& p2 = c.vertices[tet.v[2]].position;
            const Vec3& p3 = c.vertices[tet.v[3]].position;
            const double v = signed_volume(p0, p1, p2, p3);
            if (!is_sound_tetrahedron(p0, p1, p2, p3)) {
                ++r.inverted;
                const double rel = relative_volume(p0, p1, p2, p3);
                char text[160];
                std::snprintf(text, sizeof text, " is %s (volume %.6g, relative volume %.3g, the floor is %.0e)",
                              rel < 0.0 ? "inverted" : "degenerate", v, rel, kDegenerateRelativeVolume);
                report(o.input + ": chunk " + std::to_string(k) + ", leaf " + std::to_string(t) + text);
            }
            quality.add(radius_ratio(p0, p1, p2, p3));
            volume.add(v);
        }
        r.leaves += c.tets.size();
        match_chunk_faces(
            c,
            [&](std::uint32_t t, std::uint8_t f, bool) {
                const TetRecord& tet = c.tets[t];
                bool odd = false;
                const FaceKey key = face_key(c, tet, f, &odd);
                OpenFace face{odd,
                              k,
                              t,
                              f,
                              c.source_chunk,
                              tet.origin,
                              static_cast<std::uint8_t>(tet.faces >> (4 * f) & 0xFu),
                              face_area(c, tet, f),
                              {c.vertices[tet.v[kTetFaceCorners[f][0]]].position,
                               c.vertices[tet.v[kTetFaceCorners[f][1]]].position,
                               c.vertices[tet.v[kTetFaceCorners[f][2]]].position}};
                auto [it, inserted] = open.try_emplace(key, face);
                if (inserted) return;
                if (it->second.odd == odd)
                    report(describe_face(o.input, face) + " meets " + describe_face(o.input, it->second) +
                           " on the same side");
                else
                    ++r.interior_faces;
                open.erase(it);
            },
            [&](const std::string& msg) { report(o.input + ": chunk " + std::to_string(k) + ": " + msg); },
            r.interior_faces);
        r.peak_open_faces = std::max<std::uint64_t>(r.peak_open_faces, open.size());
        progress.advance(1, 0);
    }
    progress.finish(0);
    r.volume = volume.value();
    r.worst_radius_ratio = quality.worst();
    r.radius_ratio_p1 = quality.percentile(0.01);
    r.boundary_faces = open.size();
    CompensatedSum area;
    for (const auto& [key, face] : open) {
        area.add(face.area);
        if (face.origin_face == kInteriorFace)
            report(describe_face(o.input, face) +
                   " has no twin but lies inside its origin tetrahedron: a crack (non-conforming leaves)");
    }
    r.boundary_area = area.value();
    if (o.reference.empty()) return r;

    // Against the input: its boundary (over the chunks the leaves came from),
    // each leaf boundary face on an input boundary face, areas and volume.
    r.checked_against_reference = true;
    TetsReader input(o.reference);
    struct InputFace {
        double area;
        CompensatedSum covered;
    };
    std::unordered_map<FaceKey, InputFace, FaceKeyHash> input_open;
    CompensatedSum input_volume;
    std::uint64_t input_interior = 0;
    for (const std::uint64_t k : referenced) {
        if (k >= input.chunk_count()) break;  // reported below, per face
        input.read_chunk(k, c);
        for (const TetRecord& t : c.tets)
            input_volume.add(signed_volume(c.vertices[t.v[0]].position, c.vertices[t.v[1]].position,
                                           c.vertices[t.v[2]].position, c.vertices[t.v[3]].position));
        match_chunk_faces(
            c,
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
        if (source >= input.chunk_count()) {
            report(o.input + ": leaves name source chunk " + std::to_string(source) + " but " + o.reference + " has " +
                   std::to_string(input.chunk_count()) + " chunks: not the input they were refined from");
            continue;
        }
        input.read_chunk(source, c);
        for (const OpenFace* face : faces) {
            if (face->origin >= c.tets.size()) {
                report(describe_face(o.input, *face) + " names origin " + std::to_string(face->origin) + " of " +
                       std::to_string(c.tets.size()) + " in input chunk " + std::to_string(source));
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
