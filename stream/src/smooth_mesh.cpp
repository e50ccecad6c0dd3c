// tetstream smooth: smart Laplacian smoothing of the leaves with the input's
// vertices, edges and faces kept (smooth_mesh.h). Passes over the chunks
// (chunk_pipeline.h): each chunk settled on every core from its own leaves
// and the seam map of the previous pass; the seams merged, the positions
// written, in chunk order.
#include "tetstream/stream/smooth_mesh.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>
#include <unordered_map>
#include <vector>

#include "radius_ratio_histogram.h"
#include "tetstream/core/error.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/printable.h"
#include "tetstream/core/topology.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/chunk_pipeline.h"
#include "tetstream/stream/face_matching.h"
#include "tetstream/stream/tets_file.h"
#include "tetstream/stream/vertex_numbering.h"

namespace tetstream {
namespace {

using detail::RadiusRatioHistogram;

/// What a vertex may do: move freely (inside its input tetrahedron), move
/// within its input face's plane, or stay.
enum class Rule : std::uint8_t { free, face, fixed };

/// An input tetrahedron: its source chunk and its place there.
using OriginId = std::uint64_t;
/// The faces of one input tetrahedron a vertex lies on (bit f: face f).
using OriginFaces = std::pair<OriginId, std::uint8_t>;

constexpr std::uint64_t kNoTriangle = ~std::uint64_t(0);

Rule rule_of(std::uint32_t level, const OriginFaces* faces, std::size_t n) {
    int most = 0;
    for (std::size_t i = 0; i < n; ++i)
        most = std::max(most, std::popcount(unsigned(faces[i].second)));
    if (level == 0 || most >= 2) return Rule::fixed;
    return most == 1 ? Rule::face : Rule::free;
}

/// A vertex's star as one chunk sees it: the sum of its leaves' centroids
/// and their count, their least radius ratio, and the on-face triangle (of
/// the leaves' faces on an input face) with the least key hash, whose
/// normal is the plane's.
struct Star {
    Vec3 sum{0, 0, 0};
    std::uint32_t count = 0;
    double worst = 1.0;  ///< the least radius ratio of the star's leaves
    std::uint64_t triangle = kNoTriangle;
    Vec3 normal{0, 0, 0};
    void merge(const Star& o) {
        sum = add(sum, o.sum);
        count += o.count;
        worst = std::min(worst, o.worst);
        if (o.triangle < triangle || (o.triangle == triangle && o.normal < normal)) {
            triangle = o.triangle;
            normal = o.normal;
        }
    }
};

/// A seam vertex, merged over the chunks of one pass.
struct SeamVertex {
    Star star;
    std::vector<OriginFaces> faces;
    std::uint32_t level = 0;
    bool sent_back = false;  ///< its move failed a leaf's check in some chunk: it stays this iteration
    bool moved = false;
    Rule rule() const { return rule_of(level, faces.data(), faces.size()); }
    void merge_faces(const OriginFaces* f, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i) {
            auto it =
                std::find_if(faces.begin(), faces.end(), [&](const OriginFaces& x) { return x.first == f[i].first; });
            if (it == faces.end())
                faces.push_back(f[i]);
            else
                it->second |= f[i].second;
        }
    }
};
using SeamTable = std::unordered_map<VertexKey, SeamVertex, VertexKeyHash>;

/// One value of T for every vertex record of the file, at the record's
/// place: a scratch file (unlinked at once) read and written at offsets, so
/// that chunks may come in any order and a pass run again overwrites its
/// own. The positions between passes, and each record's flags.
template <class T>
class RecordFile {
public:
    RecordFile(const std::string& directory, const std::string& label) : file_(directory, label) {}
    void write(std::uint64_t record, const std::vector<T>& v) {
        file_.write_at(v.data(), v.size() * sizeof(T), record * sizeof(T));
    }
    void read(std::uint64_t record, std::vector<T>& v, std::size_t n) {
        v.resize(n);
        file_.read_at(v.data(), n * sizeof(T), record * sizeof(T));
    }

private:
    ScratchFile file_;
};

/// A vertex record's flags, found on the first pass and kept: whether it
/// lies on its chunk's seam, and (off the seam) its rule.
constexpr std::uint8_t kOnSeam = 1;
constexpr std::uint8_t flags_of(bool on_seam, Rule rule) {
    return std::uint8_t(on_seam) | std::uint8_t(std::uint8_t(rule) << 1);
}
constexpr Rule rule_in(std::uint8_t flags) {
    return Rule(flags >> 1);
}

using SeamRules = std::unordered_map<VertexKey, Rule, VertexKeyHash>;

/// The passes: a survey, then for each iteration a proposal (which moves
/// pass the leaves' check, and which seam vertices some chunk sends back)
/// and an application (the moves made, the next stars gathered).
enum class Stage { survey, propose, apply };

/// What a pass does, the same for every chunk.
struct PassSettings {
    const std::string* file;
    Stage stage;
    const SeamTable* seams;  ///< the last application's merge (null in the survey), with the proposal's verdicts
    const SeamRules* rules;  ///< the seam vertices' rules, from the survey
};

/// A chunk in flight (a chunk_pipeline.h slot).
struct ChunkSmooth {
    FaceMatchScratch scratch;
    std::vector<std::uint8_t> on_seam;
    std::vector<std::uint8_t> flags;  ///< kept from the first pass (flags_of)
    std::vector<Vec3> old_pos, new_pos, candidate;
    std::vector<Star> star;
    std::vector<Rule> rule;
    std::vector<std::uint8_t> moving, reverted;
    std::vector<std::uint8_t> decided;  ///< the proposal's moves (kept between its pass and the application's)
    std::vector<double> old_quality, new_quality;
    std::vector<std::pair<std::uint32_t, OriginFaces>> vertex_faces;  ///< (vertex, origin's faces), sorted
    std::vector<OriginFaces> faces;                                   ///< vertex_faces' second halves
    std::vector<std::uint32_t> faces_begin;  ///< vertex v's: faces[faces_begin[v], faces_begin[v + 1])
    std::vector<VertexKey> sent_back_keys;
    std::uint64_t moved = 0, sent_back = 0;
    std::array<std::uint64_t, 3> rules{};  ///< vertices off the seam, by rule (first pass)
    RadiusRatioHistogram quality;          ///< of the leaves at their new positions
    ChunkData out;                         ///< the chunk at its new positions, for the output
};

/// The faces of their input tetrahedra each vertex of the chunk lies on,
/// from the leaves' face codes: a leaf face on face f of its origin puts
/// its three corners on f.
void local_faces(const ChunkData& c, ChunkSmooth& s) {
    s.vertex_faces.clear();
    for (const TetRecord& t : c.tets) {
        const OriginId origin = c.source_chunk << 32 | t.origin;
        for (int f = 0; f < 4; ++f) {
            const unsigned code = t.faces >> (4 * f) & 0xFu;
            if (code == kInteriorFace) continue;
            for (const std::uint8_t corner : kTetFaceCorners[f])
                s.vertex_faces.push_back({t.v[corner], {origin, std::uint8_t(1u << code)}});
        }
    }
    std::sort(s.vertex_faces.begin(), s.vertex_faces.end(), [](const auto& a, const auto& b) {
        return a.first != b.first ? a.first < b.first : a.second.first < b.second.first;
    });
    // One entry for each (vertex, origin), its bits OR-ed.
    std::size_t out = 0;
    for (std::size_t i = 0; i < s.vertex_faces.size(); ++i) {
        if (out && s.vertex_faces[out - 1].first == s.vertex_faces[i].first &&
            s.vertex_faces[out - 1].second.first == s.vertex_faces[i].second.first)
            s.vertex_faces[out - 1].second.second |= s.vertex_faces[i].second.second;
        else
            s.vertex_faces[out++] = s.vertex_faces[i];
    }
    s.vertex_faces.resize(out);
    s.faces.clear();
    for (const auto& e : s.vertex_faces)
        s.faces.push_back(e.second);
    s.faces_begin.assign(c.vertices.size() + 1, 0);
    for (const auto& e : s.vertex_faces)
        ++s.faces_begin[e.first + 1];
    for (std::size_t v = 1; v < s.faces_begin.size(); ++v)
        s.faces_begin[v] += s.faces_begin[v - 1];
}

/// A triangle's hash from its corners' keys in order, and the normal of
/// the corners taken in key order: the same in every chunk that has it.
std::pair<std::uint64_t, Vec3> canonical_triangle(const ChunkData& c, const std::vector<Vec3>& pos,
                                                  std::array<std::uint32_t, 3> v) {
    std::sort(v.begin(), v.end(),
              [&](std::uint32_t a, std::uint32_t b) { return c.vertices[a].key < c.vertices[b].key; });
    std::uint64_t h = 0x9e3779b97f4a7c15ULL;
    for (const std::uint32_t i : v)
        h = detail::fmix64(h ^ key_hash(c.vertices[i].key));
    return {h, cross(sub(pos[v[1]], pos[v[0]]), sub(pos[v[2]], pos[v[0]]))};
}

/// Each vertex's star at positions `pos` (where the leaves' radius ratios
/// are `quality`), from this chunk's leaves.
void gather_stars(const ChunkData& c, const std::vector<Vec3>& pos, const std::vector<double>& quality,
                  ChunkSmooth& s) {
    s.star.assign(c.vertices.size(), Star{});
    for (std::size_t i = 0; i < c.tets.size(); ++i) {
        const TetRecord& t = c.tets[i];
        Vec3 centroid{0, 0, 0};
        for (const std::uint32_t v : t.v)
            centroid = add(centroid, pos[v]);
        centroid = scale(centroid, 0.25);
        for (const std::uint32_t v : t.v) {
            s.star[v].sum = add(s.star[v].sum, centroid);
            ++s.star[v].count;
            s.star[v].worst = std::min(s.star[v].worst, quality[i]);
        }
        for (int f = 0; f < 4; ++f) {
            if ((t.faces >> (4 * f) & 0xFu) == kInteriorFace) continue;
            const auto& k = kTetFaceCorners[f];
            const auto [h, normal] = canonical_triangle(c, pos, {t.v[k[0]], t.v[k[1]], t.v[k[2]]});
            for (const std::uint8_t corner : k) {
                Star& st = s.star[t.v[corner]];
                if (h < st.triangle || (h == st.triangle && normal < st.normal)) st.triangle = h, st.normal = normal;
            }
        }
    }
}

/// The first pass: each record's seam flag and, off the seam, its rule.
void survey_chunk(const ChunkData& c, std::uint64_t k, const PassSettings& p, ChunkSmooth& s) {
    CrossChunkNumbering::find_seam(c, k, *p.file, s.scratch, s.on_seam);
    local_faces(c, s);
    s.flags.resize(c.vertices.size());
    for (std::size_t v = 0; v < c.vertices.size(); ++v) {
        const std::uint32_t b = s.faces_begin[v], e = s.faces_begin[v + 1];
        const Rule rule = rule_of(c.vertices[v].level, s.faces.data() + b, e - b);
        s.flags[v] = flags_of(s.on_seam[v], rule);
        if (!s.on_seam[v]) ++s.rules[std::size_t(rule)];
    }
}

/// Rules and stars of the chunk's vertices: their own, or for a seam
/// vertex the seam map's, merged over every chunk that holds it.
void settle_rules(const ChunkData& c, const PassSettings& p, ChunkSmooth& s) {
    s.rule.resize(c.vertices.size());
    for (std::size_t v = 0; v < c.vertices.size(); ++v) {
        if (!(s.flags[v] & kOnSeam)) {
            s.rule[v] = rule_in(s.flags[v]);
            continue;
        }
        const auto star = p.seams->find(c.vertices[v].key);
        const auto rule = p.rules->find(c.vertices[v].key);
        if (star == p.seams->end() || rule == p.rules->end())
            throw FormatError(*p.file + ": a seam vertex of one pass is missing from the next (the file changed?)");
        s.rule[v] = rule->second;
        s.star[v] = star->second.star;
    }
}

/// Where vertex v would go: its star's centroid, within its face's plane
/// for a face vertex.
Vec3 candidate_of(const Vec3& at, const Star& star, Rule rule) {
    const Vec3 d = sub(scale(star.sum, 1.0 / double(star.count)), at);
    if (rule == Rule::free) return add(at, d);
    const double nn = dot(star.normal, star.normal);
    if (!(nn > 0)) return at;
    return add(at, sub(d, scale(star.normal, dot(star.normal, d) / nn)));
}

double quality_of(const std::array<Vec3, 4>& q) {
    return detail::leaf_radius_ratio(q[0], q[1], q[2], q[3], orient3d(q[0], q[1], q[2], q[3]));
}

/// Each vertex's candidate, and whether it may move: not fixed, not sent
/// back (a seam vertex, by the previous proposal), going somewhere.
void candidates(const ChunkData& c, const PassSettings& p, ChunkSmooth& s) {
    const std::size_t n = c.vertices.size();
    s.candidate.resize(n);
    s.moving.assign(n, 0);
    for (std::size_t v = 0; v < n; ++v) {
        if (s.rule[v] == Rule::fixed || s.star[v].count == 0) continue;
        if ((s.flags[v] & kOnSeam) && p.seams->at(c.vertices[v].key).sent_back) continue;
        s.candidate[v] = candidate_of(s.old_pos[v], s.star[v], s.rule[v]);
        s.moving[v] = s.candidate[v] != s.old_pos[v];
    }
}

/// The leaves' radius ratios at positions `pos`.
void qualities(const ChunkData& c, const std::vector<Vec3>& pos, std::vector<double>& out) {
    out.resize(c.tets.size());
    for (std::size_t t = 0; t < c.tets.size(); ++t) {
        const auto& v = c.tets[t].v;
        out[t] = quality_of({pos[v[0]], pos[v[1]], pos[v[2]], pos[v[3]]});
    }
}

/// Whether leaf t passes with the moving corners flagged in `at` (bit i:
/// corner i at its candidate): sound, and not below the worst of the leaves
/// that were around the corners it moves (so the mesh's worst leaf never
/// gets worse).
bool leaf_passes(const ChunkData& c, std::size_t t, unsigned at, const ChunkSmooth& s, double* quality = nullptr) {
    std::array<Vec3, 4> q;
    for (int i = 0; i < 4; ++i) {
        const std::uint32_t v = c.tets[t].v[i];
        q[i] = at >> i & 1u ? s.candidate[v] : s.old_pos[v];
    }
    double floor = s.old_quality[t];
    for (int i = 0; i < 4; ++i)
        if (at >> i & 1u) floor = std::min(floor, s.star[c.tets[t].v[i]].worst);
    const double r = quality_of(q);
    if (quality) *quality = r;
    return is_sound_tetrahedron(q[0], q[1], q[2], q[3]) && r >= floor;
}

/// Whether leaf t passes with its moving corners off the seam at their
/// candidates and its moving seam corners at theirs or not, in every
/// combination: whatever other chunks say of a seam vertex, this leaf
/// stays good. Returns the corners to send back if it fails: those off the
/// seam first, the seam's once none is left.
unsigned robust_failure(const ChunkData& c, std::size_t t, const ChunkSmooth& s) {
    unsigned local = 0, seam = 0;
    for (int i = 0; i < 4; ++i) {
        const std::uint32_t v = c.tets[t].v[i];
        if (s.moving[v]) ((s.flags[v] & kOnSeam) ? seam : local) |= 1u << i;
    }
    if (!(local | seam)) return 0;
    // Every subset of the seam corners, by the usual subset walk.
    for (unsigned sub = seam;; sub = (sub - 1) & seam) {
        if (!leaf_passes(c, t, local | sub, s)) return local ? local : seam;
        if (sub == 0) break;
    }
    return 0;
}

/// The proposal: every candidate tried at once; a leaf that fails sends
/// corners back (robust_failure), then the leaves around a vertex sent
/// back are tried again, until every leaf passes. The seam vertices sent
/// back go to the merge, which fixes them everywhere.
void propose_moves(const ChunkData& c, ChunkSmooth& s) {
    const std::size_t n = c.vertices.size();
    s.reverted.assign(n, 1);  // the first round tries every leaf that moves
    std::vector<std::uint8_t> now(n);
    for (bool changed = true; changed;) {
        changed = false;
        std::fill(now.begin(), now.end(), 0);
        for (std::size_t t = 0; t < c.tets.size(); ++t) {
            const auto& v = c.tets[t].v;
            if (!(s.reverted[v[0]] | s.reverted[v[1]] | s.reverted[v[2]] | s.reverted[v[3]])) continue;
            const unsigned back = robust_failure(c, t, s);
            for (int i = 0; i < 4; ++i) {
                if (!(back >> i & 1u)) continue;
                const std::uint32_t u = v[i];
                s.moving[u] = 0;
                now[u] = 1;
                changed = true;
                ++s.sent_back;
                if (s.flags[u] & kOnSeam) s.sent_back_keys.push_back(c.vertices[u].key);
            }
        }
        s.reverted.swap(now);
    }
}

/// The application: the proposal's moves, less the seam vertices any chunk
/// sent back. Every leaf passed the proposal with its seam corners moved or
/// not in every combination, so every leaf passes now; checked again, as a
/// failure here would be a fault of this code, not of the input.
void apply_moves(const ChunkData& c, std::uint64_t k, const PassSettings& p, ChunkSmooth& s) {
    for (std::size_t v = 0; v < c.vertices.size(); ++v)
        s.moving[v] = s.moving[v] && s.decided[v];
    s.new_quality.resize(c.tets.size());
    for (std::size_t t = 0; t < c.tets.size(); ++t) {
        unsigned at = 0;
        for (int i = 0; i < 4; ++i)
            at |= unsigned(s.moving[c.tets[t].v[i]]) << i;
        double& quality = s.new_quality[t] = s.old_quality[t];
        if (at && !leaf_passes(c, t, at, s, &quality))
            throw Error(*p.file + ": chunk " + std::to_string(k) + ", leaf " + std::to_string(t) +
                        " fails the smoothing's check after it passed the proposal (a fault of tetstream smooth)");
        s.quality.add(quality);
    }
    for (std::size_t v = 0; v < c.vertices.size(); ++v)
        if (s.moving[v]) s.new_pos[v] = s.candidate[v], s.moved += !(s.flags[v] & kOnSeam);
}

void smooth_chunk(const ChunkData& c, std::uint64_t k, const PassSettings& p, ChunkSmooth& s) {
    s.moved = s.sent_back = 0;
    s.sent_back_keys.clear();
    s.rules = {};
    s.new_pos = s.old_pos;
    s.quality.clear();
    qualities(c, s.old_pos, s.old_quality);
    if (p.stage == Stage::survey) {
        survey_chunk(c, k, p, s);
        gather_stars(c, s.new_pos, s.old_quality, s);
        for (const double q : s.old_quality)
            s.quality.add(q);
        return;
    }
    gather_stars(c, s.old_pos, s.old_quality, s);
    settle_rules(c, p, s);
    candidates(c, p, s);
    if (p.stage == Stage::propose) {
        propose_moves(c, s);
        s.decided = s.moving;
        return;
    }
    apply_moves(c, k, p, s);
    gather_stars(c, s.new_pos, s.new_quality, s);  // the next proposal's stars
}

/// The seam vertices of one chunk into the pass's merge, in chunk order:
/// sums added, the first pass's faces joined.
void merge_seams(const ChunkData& c, const ChunkSmooth& s, bool survey, SeamTable& next) {
    for (std::size_t v = 0; v < c.vertices.size(); ++v) {
        if (!(s.flags[v] & kOnSeam)) continue;
        SeamVertex& m = next[c.vertices[v].key];
        m.level = c.vertices[v].level;
        m.star.merge(s.star[v]);
        if (survey) m.merge_faces(s.faces.data() + s.faces_begin[v], s.faces_begin[v + 1] - s.faces_begin[v]);
        m.moved |= s.new_pos[v] != s.old_pos[v];
    }
}

QualitySummary summary_of(const RadiusRatioHistogram& h) {
    return {h.worst(), h.percentile(0.01), h.percentile(0.5)};
}

/// The passes of a smoothing, over one reader.
class Smoother {
public:
    Smoother(const SmoothOptions& o, TetsReader& in)
        : o_(o),
          in_(in),
          positions_{
              std::make_unique<RecordFile<Vec3>>(directory_of(o.output), printable(o.output) + " (positions spool)"),
              std::make_unique<RecordFile<Vec3>>(directory_of(o.output), printable(o.output) + " (positions spool)")},
          flags_(directory_of(o.output), printable(o.output) + " (flags spool)"),
          decisions_(directory_of(o.output), printable(o.output) + " (decisions spool)"),
          progress_(o.progress, "smooth", in.chunk_count() * (2 * o.iterations + 1)) {
        first_record_.push_back(0);
        for (const ChunkEntry& e : in.index())
            first_record_.push_back(first_record_.back() + e.vertex_count);
        report_.threads = pipeline_threads(o.threads);
    }

    SmoothReport run() {
        pass(Stage::survey, nullptr);  // seams, rules, the first stars and the quality before
        report_.before = summary_of(quality_);
        for (unsigned i = 0; i < o_.iterations; ++i)
            iterate(i + 1 == o_.iterations);
        report_.after = summary_of(quality_);
        progress_.finish(0);
        return report_;
    }

private:
    /// One iteration: a proposal, then its application.
    void iterate(bool last) {
        pass(Stage::propose, nullptr);
        std::unique_ptr<TetsWriter> writer;
        if (last) {
            TetsHeader header = in_.header();
            header.generator = o_.generator;
            writer = std::make_unique<TetsWriter>(o_.output, header);
        }
        pass(Stage::apply, writer.get());
        if (writer) writer->finish(in_.summary().source_chunk_count);
    }

    /// One pass over the chunks.
    void pass(Stage stage, TetsWriter* writer) {
        SeamTable next;
        std::vector<VertexKey> sent_back;
        std::uint64_t moved = 0, sent = 0;
        quality_.clear();
        const PassSettings settings{&in_.path(), stage, stage == Stage::survey ? nullptr : &seams_, &seam_rules_};
        for_each_chunk<ChunkSmooth>(
            in_, 0, in_.chunk_count(), ChunkPipelineSettings{o_.threads},
            [&](std::uint64_t k, const ChunkData& c, ChunkSmooth& s) {
                read_chunk_state(stage, k, c, s);
                smooth_chunk(c, k, settings, s);
                if (writer) write_chunk(c, s, *writer);
            },
            [&](std::uint64_t k, const ChunkData& c, const ChunkSmooth& s) {
                if (stage == Stage::propose) {
                    decisions_.write(first_record_[k], s.decided);
                    sent_back.insert(sent_back.end(), s.sent_back_keys.begin(), s.sent_back_keys.end());
                    sent += s.sent_back;
                } else {
                    merge_seams(c, s, stage == Stage::survey, next);
                    positions_[1]->write(first_record_[k], s.new_pos);
                    moved += s.moved;
                    quality_.merge(s.quality);
                }
                if (stage == Stage::survey) {
                    flags_.write(first_record_[k], s.flags);
                    report_.leaves += c.tets.size();
                    for (int r = 0; r < 3; ++r)
                        rules_[r] += s.rules[r];
                }
                progress_.advance(1, 0);
            });
        ++report_.passes;
        if (stage == Stage::propose) {
            for (const VertexKey& key : sent_back)
                seams_.at(key).sent_back = true;
            report_.sent_back.push_back(sent);
            return;
        }
        if (stage == Stage::survey) take_rules(next);
        if (stage == Stage::apply) {
            for (const SeamTable::value_type& e : next)
                moved += e.second.moved;
            report_.moved.push_back(moved);
        }
        seams_ = std::move(next);
        std::swap(positions_[0], positions_[1]);
    }

    /// The chunk's positions before this pass, and what earlier passes
    /// found of its records.
    void read_chunk_state(Stage stage, std::uint64_t k, const ChunkData& c, ChunkSmooth& s) {
        if (stage == Stage::survey) {
            positions_of(c, s.old_pos);
            return;
        }
        positions_[0]->read(first_record_[k], s.old_pos, c.vertices.size());
        flags_.read(first_record_[k], s.flags, c.vertices.size());
        if (stage == Stage::apply) decisions_.read(first_record_[k], s.decided, c.vertices.size());
    }

    /// The seam vertices' rules from the survey's merged faces, and the
    /// count of distinct vertices by rule.
    void take_rules(SeamTable& survey) {
        for (SeamTable::value_type& e : survey) {
            const Rule r = e.second.rule();
            seam_rules_.emplace(e.first, r);
            ++rules_[std::size_t(r)];
            e.second.faces = {};
        }
        report_.free_vertices = rules_[0];
        report_.face_vertices = rules_[1];
        report_.fixed_vertices = rules_[2];
    }

    static void positions_of(const ChunkData& c, std::vector<Vec3>& pos) {
        pos.resize(c.vertices.size());
        for (std::size_t v = 0; v < c.vertices.size(); ++v)
            pos[v] = c.vertices[v].position;
    }

    static void write_chunk(const ChunkData& c, ChunkSmooth& s, TetsWriter& writer) {
        s.out.source_chunk = c.source_chunk;
        s.out.sequence = c.sequence;
        s.out.vertices = c.vertices;
        s.out.tets = c.tets;
        s.out.origins = c.origins;
        for (std::size_t v = 0; v < c.vertices.size(); ++v)
            s.out.vertices[v].position = s.new_pos[v];
        writer.append_chunk(s.out);
    }

    const SmoothOptions& o_;
    TetsReader& in_;
    std::array<std::unique_ptr<RecordFile<Vec3>>, 2> positions_;  ///< [0] this pass reads, [1] it writes
    RecordFile<std::uint8_t> flags_, decisions_;
    ProgressThrottle progress_;
    std::vector<std::uint64_t> first_record_;
    SeamTable seams_;
    SeamRules seam_rules_;
    std::array<std::uint64_t, 3> rules_{};
    RadiusRatioHistogram quality_;
    SmoothReport report_;
};

}  // namespace

SmoothReport smooth_mesh(const SmoothOptions& o) {
    if (o.iterations == 0) throw SettingError("smoothing needs at least one iteration");
    TetsReader in(o.input);
    if (in.header().kind != TetsKind::leaves)
        throw SettingError(printable(o.input) +
                           ": an input mesh, not leaves: its vertices are all input vertices, "
                           "which smoothing keeps");
    return Smoother(o, in).run();
}

}  // namespace tetstream
