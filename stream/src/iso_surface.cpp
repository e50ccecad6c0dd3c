// tetstream surface: marching tetrahedra over the leaves, chunk by chunk
// (iso_surface.h). Each chunk is cut on every core; its points are numbered
// across chunks, and written, in chunk order.
#include "tetstream/stream/iso_surface.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "tetstream/core/error.h"
#include "tetstream/core/marching_tetrahedra.h"
#include "tetstream/core/printable.h"
#include "tetstream/stream/chunk_pipeline.h"
#include "tetstream/stream/detail/key_index.h"
#include "tetstream/stream/face_matching.h"
#include "tetstream/stream/surface_writer.h"
#include "tetstream/stream/tets_file.h"
#include "tetstream/stream/vertex_numbering.h"

namespace tetstream {
namespace {

/// What the cut needs to know of the job.
struct CutSettings {
    const std::string* file;
    std::uint32_t attribute;
    double iso;
};

/// A chunk in flight (a chunk_pipeline.h slot): its cut, over points of
/// its own, first seen first.
struct ChunkCut {
    FaceMatchScratch scratch;
    std::vector<TetRecord> cut_tets;  ///< the leaves the level set passes through
    detail::KeyIndex index;           ///< point by the key of its edge
    std::vector<SurfacePoint> points;
    std::vector<VertexKey> keys;
    std::vector<std::uint8_t> seam;  ///< on a face the chunk leaves open: another chunk may hold it
    std::vector<std::array<std::uint32_t, 3>> triangles;
    std::uint64_t cut_leaves = 0;
    double value_min = HUGE_VAL, value_max = -HUGE_VAL;
};

[[noreturn]] void bad_value(const CutSettings& s, std::uint64_t chunk, std::size_t vertex, double value) {
    char text[160];
    std::snprintf(text, sizeof text, ": chunk %llu, vertex %zu: attribute %u is %g, not a finite value",
                  static_cast<unsigned long long>(chunk), vertex, s.attribute, value);
    throw FormatError(*s.file + text);
}

/// The point where the level set cuts the edge (a, b) of the chunk: made
/// from its corners in key order, so any chunk holding the edge makes it
/// bit for bit.
std::uint32_t cut_point(const Vertex& a, const Vertex& b, const CutSettings& s, ChunkCut& out) {
    const CanonicalEdge edge = canonical_edge(a, b);
    const Vertex* lo = edge.lo;
    const Vertex* hi = edge.hi;
    const VertexKey key = midpoint_key(lo->key, hi->key);
    bool fresh = false;
    const std::uint32_t index = out.index.find_or_add(key, static_cast<std::uint32_t>(out.points.size()), fresh);
    if (!fresh) return index;
    const double t = iso_fraction(lo->attributes[s.attribute], hi->attributes[s.attribute], s.iso);
    SurfacePoint& p = out.points.emplace_back();
    for (int k = 0; k < 3; ++k)
        p.position[k] = lo->position[k] + t * (hi->position[k] - lo->position[k]);
    for (int i = 0; i < kMaxVertexAttributes; ++i)
        p.attributes[i] = lo->attributes[i] + t * (hi->attributes[i] - lo->attributes[i]);
    p.attributes[s.attribute] = s.iso;
    p.level = std::max(lo->level, hi->level);
    out.keys.push_back(key);
    out.seam.push_back(0);  // mark_seam_points sets it
    return index;
}

unsigned inside_mask(const ChunkData& c, const TetRecord& t, const CutSettings& s) {
    std::array<double, 4> f;
    for (int i = 0; i < 4; ++i)
        f[i] = c.vertices[t.v[i]].attributes[s.attribute];
    return iso_inside_mask(f, s.iso);
}

/// The leaves the level set passes through.
void find_cut_leaves(const ChunkData& c, const CutSettings& s, ChunkCut& out) {
    out.cut_tets.clear();
    for (const TetRecord& t : c.tets)
        if (iso_polygon(inside_mask(c, t, s)).count) out.cut_tets.push_back(t);
}

/// Marks the points another chunk can hold: those on a cut edge of a face
/// the cut leaves leave open. Every leaf around a cut edge is cut, so a
/// face with a cut edge that no cut leaf of the chunk shares is open in the
/// chunk: its twin is in another chunk. Matching the cut leaves alone is a
/// third of the work of matching the chunk.
void mark_seam_points(const ChunkData& c, std::uint64_t k, const CutSettings& s, ChunkCut& out) {
    std::uint64_t interior = 0;
    match_tet_faces(
        c.vertices.size(), out.cut_tets, out.scratch,
        [&](std::uint32_t t, std::uint8_t f, bool) {
            const auto& face = kTetFaceCorners[f];
            for (int i = 0; i < 3; ++i) {
                const Vertex& a = c.vertices[out.cut_tets[t].v[face[i]]];
                const Vertex& b = c.vertices[out.cut_tets[t].v[face[(i + 1) % 3]]];
                if ((a.attributes[s.attribute] < s.iso) == (b.attributes[s.attribute] < s.iso)) continue;
                const CanonicalEdge e = canonical_edge(a, b);  // a cut edge of a cut leaf: cut_point added it
                out.seam[out.index.at(midpoint_key(e.lo->key, e.hi->key))] = 1;
            }
        },
        [&](const std::string& msg) {
            throw FormatError(*s.file + ": chunk " + std::to_string(k) + ": " + msg + " (run tetstream verify)");
        },
        interior);
}

/// The cut of one leaf: a triangle, or a quadrilateral split along its
/// shorter diagonal (the diagonal lies inside the leaf, so the choice is the
/// leaf's alone).
void cut_leaf(const ChunkData& c, const TetRecord& t, const CutSettings& s, ChunkCut& out) {
    const IsoPolygon& polygon = iso_polygon(inside_mask(c, t, s));
    std::array<std::uint32_t, 4> q{};
    for (int k = 0; k < polygon.count; ++k) {
        const auto& e = kTetEdgeCorners[polygon.edges[k]];
        q[k] = cut_point(c.vertices[t.v[e[0]]], c.vertices[t.v[e[1]]], s, out);
    }
    if (polygon.count == 3) {
        out.triangles.push_back({q[0], q[1], q[2]});
        return;
    }
    const auto& p = out.points;
    const double d02 = squared_distance(p[q[0]].position, p[q[2]].position);
    const double d13 = squared_distance(p[q[1]].position, p[q[3]].position);
    if (d02 <= d13) {
        out.triangles.push_back({q[0], q[1], q[2]});
        out.triangles.push_back({q[0], q[2], q[3]});
    } else {
        out.triangles.push_back({q[1], q[2], q[3]});
        out.triangles.push_back({q[1], q[3], q[0]});
    }
}

void cut_chunk(const ChunkData& c, std::uint64_t k, const CutSettings& s, ChunkCut& out) {
    out.index.clear();
    out.points.clear();
    out.keys.clear();
    out.seam.clear();
    out.triangles.clear();
    out.value_min = HUGE_VAL;
    out.value_max = -HUGE_VAL;
    for (std::size_t i = 0; i < c.vertices.size(); ++i) {
        const double v = c.vertices[i].attributes[s.attribute];
        if (!std::isfinite(v)) bad_value(s, k, i, v);
        out.value_min = std::min(out.value_min, v);
        out.value_max = std::max(out.value_max, v);
    }
    find_cut_leaves(c, s, out);
    out.cut_leaves = out.cut_tets.size();
    for (const TetRecord& t : out.cut_tets)
        cut_leaf(c, t, s, out);
    mark_seam_points(c, k, s, out);
}

/// The whole surface, held for smoothing.
struct HeldSurface {
    std::vector<SurfacePoint> points;
    std::vector<SurfaceTriangle> triangles;
};

/// Where a chunk's new points and triangles go: the writer, or memory.
class SurfaceSink {
public:
    SurfaceSink(SurfaceWriter& writer, HeldSurface* held) : writer_(writer), held_(held) {}
    /// The cut's points that got a new number (`fresh`), in the order of
    /// their numbers, and its triangles over the numbers `global`.
    void add(const ChunkCut& cut, const std::vector<std::uint32_t>& fresh, const std::vector<std::uint64_t>& global) {
        points_.clear();
        for (const std::uint32_t i : fresh)
            points_.push_back(cut.points[i]);
        triangles_.clear();
        for (const auto& t : cut.triangles)
            triangles_.push_back({global[t[0]], global[t[1]], global[t[2]]});
        if (held_) {
            held_->points.insert(held_->points.end(), points_.begin(), points_.end());
            held_->triangles.insert(held_->triangles.end(), triangles_.begin(), triangles_.end());
            return;
        }
        corners_.clear();
        for (const auto& t : cut.triangles)
            corners_.push_back({cut.points[t[0]].position, cut.points[t[1]].position, cut.points[t[2]].position});
        writer_.add_points(points_.data(), points_.size());
        writer_.add_triangles(triangles_.data(), corners_.data(), triangles_.size());
    }

private:
    SurfaceWriter& writer_;
    HeldSurface* held_;
    std::vector<SurfacePoint> points_;
    std::vector<SurfaceTriangle> triangles_;
    std::vector<std::array<Vec3, 3>> corners_;
};

/// The neighbours of every point (compressed rows), and which points lie on
/// an edge of one triangle (the rim: they stay where they are).
struct SurfaceGraph {
    std::vector<std::uint64_t> start, neighbour;
    std::vector<std::uint8_t> fixed;
    std::uint64_t open_edges = 0, non_manifold_edges = 0;
};

/// Each point's neighbours from the triangles around it: every triangle
/// names two neighbours of each of its corners, so a point's list holds
/// each of its edges once for each triangle on it; sorted (a few entries,
/// on every core), a run of one is an edge on the rim and a run of three or
/// more an edge in three triangles.
SurfaceGraph surface_graph(const HeldSurface& s) {
    const std::size_t n = s.points.size();
    std::vector<std::uint64_t> first(n + 1, 0);
    for (const SurfaceTriangle& t : s.triangles)
        for (const std::uint64_t c : t)
            first[c + 1] += 2;
    for (std::size_t p = 1; p <= n; ++p)
        first[p] += first[p - 1];
    std::vector<std::uint64_t> around(first[n]);
    std::vector<std::uint64_t> at(first.begin(), first.end() - 1);
    for (const SurfaceTriangle& t : s.triangles)
        for (int k = 0; k < 3; ++k) {
            around[at[t[k]]++] = t[(k + 1) % 3];
            around[at[t[k]]++] = t[(k + 2) % 3];
        }
    SurfaceGraph g;
    g.fixed.assign(n, 0);
    std::vector<std::uint64_t> distinct(n + 1, 0), open(n, 0), crowded(n, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
        for (std::size_t p = range.begin(); p != range.end(); ++p) {
            std::uint64_t* begin = around.data() + first[p];
            std::uint64_t* const end = around.data() + first[p + 1];
            std::sort(begin, end);
            std::uint64_t* out = begin;
            for (std::uint64_t* run = begin; run != end;) {
                std::uint64_t* next = run;
                while (next != end && *next == *run)
                    ++next;
                g.fixed[p] |= next - run == 1;
                open[p] += next - run == 1 && *run > p;
                crowded[p] += next - run > 2 && *run > p;
                *out++ = *run;
                run = next;
            }
            distinct[p + 1] = std::uint64_t(out - begin);
        }
    });
    for (std::size_t p = 1; p <= n; ++p)
        distinct[p] += distinct[p - 1];
    g.start = distinct;
    g.neighbour.resize(g.start[n]);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
        for (std::size_t p = range.begin(); p != range.end(); ++p)
            std::copy_n(around.data() + first[p], g.start[p + 1] - g.start[p], g.neighbour.data() + g.start[p]);
    });
    for (std::size_t p = 0; p < n; ++p) {
        g.open_edges += open[p];
        g.non_manifold_edges += crowded[p];
    }
    return g;
}

/// One umbrella step of weight `w` for every point not fixed, from `from`
/// into `to`: Jacobi, so the result does not depend on the order or the
/// threads.
void umbrella_step(const SurfaceGraph& g, double w, const std::vector<Vec3>& from, std::vector<Vec3>& to) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, from.size(), 4096), [&](const auto& range) {
        for (std::size_t p = range.begin(); p != range.end(); ++p) {
            to[p] = from[p];
            const std::uint64_t n = g.start[p + 1] - g.start[p];
            if (g.fixed[p] || n == 0) continue;
            Vec3 mean{0, 0, 0};
            for (std::uint64_t k = g.start[p]; k < g.start[p + 1]; ++k)
                mean = add(mean, from[g.neighbour[k]]);
            mean = scale(mean, 1.0 / double(n));
            to[p] = add(from[p], scale(sub(mean, from[p]), w));
        }
    });
}

/// Taubin's lambda|mu smoothing (1995): a shrinking step, then an
/// inflating one of slightly larger weight, which together damp the
/// surface's high frequencies and keep its size. The positions are
/// smoothed apart from the points' other data (24 bytes a point, not 64).
void taubin_smooth(HeldSurface& s, const SurfaceGraph& g, unsigned iterations) {
    std::vector<Vec3> a(s.points.size()), b(s.points.size());
    for (std::size_t p = 0; p < s.points.size(); ++p)
        a[p] = s.points[p].position;
    for (unsigned i = 0; i < iterations; ++i) {
        umbrella_step(g, 0.5, a, b);
        umbrella_step(g, -0.53, b, a);
    }
    for (std::size_t p = 0; p < s.points.size(); ++p)
        s.points[p].position = a[p];
}

void write_held(const HeldSurface& s, SurfaceWriter& writer) {
    writer.add_points(s.points.data(), s.points.size());
    constexpr std::size_t kBlock = 1 << 14;
    std::vector<std::array<Vec3, 3>> corners;
    for (std::size_t first = 0; first < s.triangles.size(); first += kBlock) {
        const std::size_t n = std::min(kBlock, s.triangles.size() - first);
        corners.resize(n);
        for (std::size_t i = 0; i < n; ++i)
            for (int k = 0; k < 3; ++k)
                corners[i][k] = s.points[s.triangles[first + i][k]].position;
        writer.add_triangles(s.triangles.data() + first, corners.data(), n);
    }
}

std::uint32_t find_attribute(const TetsReader& in, const IsoSurfaceOptions& o) {
    const TetsHeader& h = in.header();
    if (h.attribute_count == 0)
        throw SettingError(printable(o.input) +
                           ": the leaves carry no vertex attribute to take a level set of (refine with a criterion "
                           "that samples one: the built-in sphere's phi, or a grid's)");
    if (o.attribute.empty()) return 0;
    std::string names;
    for (std::uint32_t a = 0; a < h.attribute_count; ++a) {
        if (h.attribute_names[a] == o.attribute) return a;
        names += (a ? ", '" : "'") + printable(h.attribute_names[a]) + "'";
    }
    throw SettingError(printable(o.input) + ": no vertex attribute named '" + printable(o.attribute) + "' (it has " +
                       names + ")");
}

}  // namespace

IsoSurfaceReport extract_iso_surface(const IsoSurfaceOptions& o) {
    if (!std::isfinite(o.iso)) throw SettingError("the iso-value must be a finite number");
    TetsReader in(o.input);
    IsoSurfaceReport report;
    report.attribute = find_attribute(in, o);
    report.attribute_name = in.header().attribute_names[report.attribute];
    std::vector<std::string> names(in.header().attribute_names.begin(),
                                   in.header().attribute_names.begin() + in.header().attribute_count);
    SurfaceWriter writer(o.output, names, o.generator);
    HeldSurface held;
    SurfaceSink sink(writer, o.smooth_iterations ? &held : nullptr);
    CrossChunkNumbering numbering(in.path(), "cut point");
    const CutSettings settings{&in.path(), report.attribute, o.iso};
    ProgressThrottle progress(o.progress, "surface", in.chunk_count());
    report.value_min = HUGE_VAL;
    report.value_max = -HUGE_VAL;
    std::vector<std::uint64_t> global;
    std::vector<std::uint32_t> fresh;
    report.threads = pipeline_threads(o.threads);
    for_each_chunk<ChunkCut>(
        in, 0, in.chunk_count(), ChunkPipelineSettings{o.threads},
        [&](std::uint64_t k, const ChunkData& c, ChunkCut& cut) { cut_chunk(c, k, settings, cut); },
        [&](std::uint64_t k, const ChunkData& c, const ChunkCut& cut) {
            fresh.clear();
            numbering.number_points(
                cut.points.size(), [&](std::size_t i) -> const VertexKey& { return cut.keys[i]; },
                [&](std::size_t i) -> const Vec3& { return cut.points[i].position; }, k, cut.seam, global,
                [&](std::size_t i) { fresh.push_back(static_cast<std::uint32_t>(i)); });
            sink.add(cut, fresh, global);
            report.leaves += c.tets.size();
            report.cut_leaves += cut.cut_leaves;
            report.value_min = std::min(report.value_min, cut.value_min);
            report.value_max = std::max(report.value_max, cut.value_max);
            progress.advance(1, 0);
        });
    if (o.smooth_iterations) {
        SurfaceGraph graph;
        tbb::task_arena(static_cast<int>(report.threads)).execute([&] {
            graph = surface_graph(held);
            taubin_smooth(held, graph, o.smooth_iterations);
        });
        report.edges_counted = true;
        report.open_edges = graph.open_edges;
        report.non_manifold_edges = graph.non_manifold_edges;
        write_held(held, writer);
    }
    writer.finish();
    progress.finish(0);
    report.points = writer.point_count();
    report.triangles = writer.triangle_count();
    report.shared_points = numbering.shared_points();
    report.peak_seam_map = numbering.seam_vertices();  // the map only grows
    return report;
}

}  // namespace tetstream
