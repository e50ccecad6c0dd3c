// tetstream-bench-quality-levels: the radius ratio of leaves, level by
// level, for the quality study (docs/quality.md, bench/quality.sh).
//
//   tetstream-bench-quality-levels levels LEAVES.tets...
//   tetstream-bench-quality-levels vtk MESH.tets --uniform L
//   tetstream-bench-quality-levels vtk MESH.tets --sphere CX CY CZ R H
//
// `levels` reads leaves files (a refine's or a smooth's outputs), all into
// one table; a leaf's level is its deepest corner's. `vtk` refines the
// input mesh with VTK 9.1's vtkStreamingTessellator (built with the peer
// only): every edge to depth 1, 2, ..., L, one run each, or the built-in
// sphere's rule (split an edge longer than H that
// phi changes sign along or whose midpoint lies within half its length of
// the sphere), and takes each leaf's level from its corners as tetstream
// does. The rule's hook sees only the midpoint record, which VTK makes as
// the average of the endpoints' records: a level l carried as the two
// fields l and l^2 averages to (a + b)/2 and (a^2 + b^2)/2, from which
// max(a, b) is exact, and the hook writes max(a, b) + 1 and its square into
// the new vertex.
//
// Prints, for each level, the count, the worst, 1st percentile, median and
// mean radius ratio (lines "# level L count N worst W p1 P median M mean
// A"), then a table of 25 bins of the radius ratio over [0, 1] under a
// header line ("ratio level_1 ..."): the bin's centre and, for each level
// that has leaves, the fraction of that level's leaves in it (gnuplot's
// `using 1:N`, titled by the header). Asserts nothing.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "tetstream/core/geometry.h"
#include "tetstream/stream/tets_file.h"

#ifdef TETSTREAM_PEER_VTK
#include <vtkEdgeSubdivisionCriterion.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkStreamingTessellator.h>
#endif

using namespace tetstream;

namespace {

constexpr int kBins = 25;

/// Radius ratios by level.
struct Levels {
    std::vector<std::vector<double>> ratios;
    void add(std::uint32_t level, double q) {
        if (ratios.size() <= level) ratios.resize(level + 1);
        ratios[level].push_back(q);
    }
};

void print(Levels& l) {
    for (std::size_t level = 0; level < l.ratios.size(); ++level) {
        std::vector<double>& r = l.ratios[level];
        if (r.empty()) continue;
        std::sort(r.begin(), r.end());
        double mean = 0;
        for (const double q : r)
            mean += q;
        mean /= double(r.size());
        std::printf("# level %zu count %zu worst %.4f p1 %.4f median %.4f mean %.4f\n", level, r.size(), r.front(),
                    r[r.size() / 100], r[r.size() / 2], mean);
    }
    std::printf("ratio");
    for (std::size_t level = 0; level < l.ratios.size(); ++level)
        if (!l.ratios[level].empty()) std::printf(" level_%zu", level);
    std::printf("\n");
    for (int b = 0; b < kBins; ++b) {
        std::printf("%.3f", (b + 0.5) / kBins);
        for (const std::vector<double>& r : l.ratios) {
            if (r.empty()) continue;
            const auto lo = std::lower_bound(r.begin(), r.end(), double(b) / kBins);
            const auto hi = b + 1 == kBins ? r.end() : std::lower_bound(r.begin(), r.end(), double(b + 1) / kBins);
            std::printf(" %.5f", double(hi - lo) / double(r.size()));
        }
        std::printf("\n");
    }
}

void add_file(const std::string& path, Levels& l) {
    TetsReader in(path);
    ChunkData c;
    for (std::uint64_t k = 0; k < in.chunk_count(); ++k) {
        in.read_chunk(k, c);
        for (const TetRecord& t : c.tets) {
            const Vertex* v[4] = {&c.vertices[t.v[0]], &c.vertices[t.v[1]], &c.vertices[t.v[2]], &c.vertices[t.v[3]]};
            const std::uint32_t level = std::max({v[0]->level, v[1]->level, v[2]->level, v[3]->level});
            l.add(level, radius_ratio(v[0]->position, v[1]->position, v[2]->position, v[3]->position));
        }
    }
}

#ifdef TETSTREAM_PEER_VTK

/// Record: x y z, three parametric coordinates, then the fields
/// sign(phi), |x|^2, level, level^2.
constexpr int kFieldStart = 6;

class LevelCriterion : public vtkEdgeSubdivisionCriterion {
public:
    static LevelCriterion* New();
    vtkTypeMacro(LevelCriterion, vtkEdgeSubdivisionCriterion);
    bool uniform = true;
    double cx = 0, cy = 0, cz = 0, radius = 0, min_length2 = 0;

    double phi(const double* x) const {
        const double dx = x[0] - cx, dy = x[1] - cy, dz = x[2] - cz;
        return std::sqrt(dx * dx + dy * dy + dz * dz) - radius;
    }

    bool EvaluateLocationAndFields(double* m, int field_start) override {
        double* f = m + field_start;
        const double m2 = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
        if (!uniform) {
            const double length2 = 4.0 * (f[1] - m2);
            if (!(length2 > min_length2)) return false;
            const double phi_m = phi(m);
            if (!(f[0] == 0.0 || 4.0 * phi_m * phi_m < length2)) return false;
            f[0] = phi_m < 0.0 ? -1.0 : 1.0;
        }
        f[1] = m2;
        const double s = 2.0 * f[2], q = 2.0 * f[3];
        const double deepest = std::round(0.5 * (s + std::sqrt(std::max(0.0, 2.0 * q - s * s))));
        f[2] = deepest + 1.0;
        f[3] = f[2] * f[2];
        return true;
    }

protected:
    LevelCriterion() = default;
};

vtkStandardNewMacro(LevelCriterion);

Levels* g_levels = nullptr;

void collect(const double* a, const double* b, const double* c, const double* d, vtkEdgeSubdivisionCriterion*, void*,
             const void*) {
    const Vec3 p[4] = {{a[0], a[1], a[2]}, {b[0], b[1], b[2]}, {c[0], c[1], c[2]}, {d[0], d[1], d[2]}};
    const double level = std::max({a[kFieldStart + 2], b[kFieldStart + 2], c[kFieldStart + 2], d[kFieldStart + 2]});
    // VTK keeps the input's orientation; the ratio is the same either way.
    g_levels->add(static_cast<std::uint32_t>(level), radius_ratio(p[0], p[1], p[2], p[3]));
}

void add_vtk(const std::string& mesh, LevelCriterion* criterion, int max_subdivisions, Levels& l) {
    g_levels = &l;
    vtkNew<vtkStreamingTessellator> tessellator;
    tessellator->SetSubdivisionAlgorithm(criterion);
    tessellator->SetEmbeddingDimension(-1, 3);
    tessellator->SetFieldSize(-1, 4);
    tessellator->SetMaximumNumberOfSubdivisions(max_subdivisions);
    tessellator->SetTetrahedronCallback(collect);
    constexpr double kParametric[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    TetsReader in(mesh);
    ChunkData c;
    for (std::uint64_t k = 0; k < in.chunk_count(); ++k) {
        in.read_chunk(k, c);
        for (const TetRecord& t : c.tets) {
            double record[4][10];
            for (int i = 0; i < 4; ++i) {
                const Vertex& v = c.vertices[t.v[i]];
                const Vec3& x = v.position;
                const double level = v.level;
                const double r[10] = {x[0],
                                      x[1],
                                      x[2],
                                      kParametric[i][0],
                                      kParametric[i][1],
                                      kParametric[i][2],
                                      criterion->phi(x.data()) < 0.0 ? -1.0 : 1.0,
                                      dot(x, x),
                                      level,
                                      level * level};
                std::copy(r, r + 10, record[i]);
            }
            tessellator->AdaptivelySample3Facet(record[0], record[1], record[2], record[3]);
        }
    }
}

#endif

[[noreturn]] void usage() {
    std::fprintf(stderr,
                 "usage: tetstream-bench-quality-levels levels LEAVES.tets...\n"
                 "       tetstream-bench-quality-levels vtk MESH.tets --uniform L | --sphere CX CY CZ R H\n");
    std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 3) usage();
    const std::string mode = argv[1];
    try {
        if (mode == "levels") {
            Levels l;
            for (int i = 2; i < argc; ++i)
                add_file(argv[i], l);
            print(l);
            return 0;
        }
#ifdef TETSTREAM_PEER_VTK
        if (mode == "vtk" && argc >= 5) {
            vtkNew<LevelCriterion> criterion;
            const std::string rule = argv[3];
            Levels l;
            if (rule == "--uniform") {
                for (int depth = 1; depth <= std::atoi(argv[4]); ++depth)
                    add_vtk(argv[2], criterion, depth, l);
            } else if (rule == "--sphere" && argc >= 9) {
                criterion->uniform = false;
                criterion->cx = std::atof(argv[4]);
                criterion->cy = std::atof(argv[5]);
                criterion->cz = std::atof(argv[6]);
                criterion->radius = std::atof(argv[7]);
                const double h = std::atof(argv[8]);
                criterion->min_length2 = h * h;
                add_vtk(argv[2], criterion, 30, l);
            } else {
                usage();
            }
            print(l);
            return 0;
        }
#else
        if (mode == "vtk") {
            std::fprintf(stderr, "tetstream-bench-quality-levels: built without VTK (libvtk9-dev)\n");
            return 3;
        }
#endif
        usage();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "tetstream-bench-quality-levels: %s\n", e.what());
        return 1;
    }
}
