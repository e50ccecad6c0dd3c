// tetstream benchmarks — VTK's vtkStreamingTessellator on the sphere workload.
//
// VTK 9.1's criterion hook sees only the midpoint record, which the
// tessellator forms as the average of the endpoint records. The rule needs
// the edge length and whether phi changes sign, so each vertex record carries
// two fields that average to exactly what is needed:
//   sigma = sign(phi)   -> the average is 0 iff the signs differ;
//   s = |x|^2           -> avg(s) - |m|^2 = |b - a|^2 / 4.
// When the criterion splits, it writes the true sigma and s of the midpoint,
// as VTK expects of EvaluateLocationAndFields. One virtual call per edge per
// sub-tetrahedron, as in any vtkEdgeSubdivisionCriterion. phi is the
// analytic sphere, or a grid sample through `sample` (peer_vtk_grid.cpp).
#include <vtkEdgeSubdivisionCriterion.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkStreamingTessellator.h>

#include <chrono>
#include <cmath>
#include <vector>

#include "peer.h"

namespace {

class SphereEdgeCriterion : public vtkEdgeSubdivisionCriterion {
public:
    static SphereEdgeCriterion* New();
    vtkTypeMacro(SphereEdgeCriterion, vtkEdgeSubdivisionCriterion);

    double cx = 0.5, cy = 0.5, cz = 0.5, radius = 0.3, min_length2 = 0.0;
    std::uint64_t evaluations = 0, samples = 0;
    tetstream::bench::PhiSampler sample = nullptr;
    const void* field = nullptr;

    double phi(const double* x) const {
        if (sample) return sample(field, x);
        const double dx = x[0] - cx, dy = x[1] - cy, dz = x[2] - cz;
        return std::sqrt(dx * dx + dy * dy + dz * dz) - radius;
    }

    bool EvaluateLocationAndFields(double* m, int field_start) override {
        ++evaluations;
        double* f = m + field_start;
        const double m2 = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
        const double length2 = 4.0 * (f[1] - m2);
        if (!(length2 > min_length2)) return false;
        ++samples;
        const double phi_m = phi(m);
        if (f[0] == 0.0 || 4.0 * phi_m * phi_m < length2) {
            f[0] = phi_m < 0.0 ? -1.0 : 1.0;
            f[1] = m2;
            return true;
        }
        return false;
    }

protected:
    SphereEdgeCriterion() = default;
};

vtkStandardNewMacro(SphereEdgeCriterion);

std::uint64_t g_leaves = 0;

void count_tetrahedron(const double*, const double*, const double*, const double*, vtkEdgeSubdivisionCriterion*, void*,
                       const void*) {
    ++g_leaves;
}

}  // namespace

namespace tetstream::bench {

PeerResult run_vtk_streaming_tessellator(const SphereWorkload& w, int max_subdivisions, int repeat, PhiSampler sample,
                                         const void* field, const std::function<void()>& before_each) {
    vtkNew<vtkStreamingTessellator> tessellator;
    vtkNew<SphereEdgeCriterion> criterion;
    criterion->sample = sample;
    criterion->field = field;
    criterion->cx = w.center[0];
    criterion->cy = w.center[1];
    criterion->cz = w.center[2];
    criterion->radius = w.radius;
    criterion->min_length2 = w.min_length * w.min_length;
    tessellator->SetSubdivisionAlgorithm(criterion);
    tessellator->SetEmbeddingDimension(-1, 3);
    tessellator->SetFieldSize(-1, 2);
    tessellator->SetMaximumNumberOfSubdivisions(max_subdivisions);
    tessellator->SetTetrahedronCallback(count_tetrahedron);

    PeerResult r;
    r.name = "VTK vtkStreamingTessellator";
    r.seconds = 1e300;
    // Vertex records are made once per vertex, as the engine's corners are
    // sampled once per vertex; each tetrahedron copies its four. The
    // parametric coordinates are those of a corner of the reference
    // tetrahedron, which VTK only interpolates.
    constexpr double kParametric[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    std::vector<std::array<double, 5>> vertex_record(w.vertices.size());
    for (std::size_t v = 0; v < w.vertices.size(); ++v) {
        const Vec3& x = w.vertices[v];
        vertex_record[v] = {x[0], x[1], x[2], criterion->phi(x.data()) < 0.0 ? -1.0 : 1.0,
                            x[0] * x[0] + x[1] * x[1] + x[2] * x[2]};
    }
    for (int rep = 0; rep < repeat; ++rep) {
        if (before_each) before_each();
        g_leaves = 0;
        criterion->evaluations = 0;
        criterion->samples = 0;
        const auto start = std::chrono::steady_clock::now();
        for (const auto& t : w.tets) {
            double record[4][8];
            for (int i = 0; i < 4; ++i) {
                const auto& v = vertex_record[t[i]];
                record[i][0] = v[0];
                record[i][1] = v[1];
                record[i][2] = v[2];
                record[i][3] = kParametric[i][0];
                record[i][4] = kParametric[i][1];
                record[i][5] = kParametric[i][2];
                record[i][6] = v[3];
                record[i][7] = v[4];
            }
            tessellator->AdaptivelySample3Facet(record[0], record[1], record[2], record[3]);
        }
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        r.seconds = std::min(r.seconds, s);
        r.leaves = g_leaves;
        r.evaluations = criterion->evaluations;
        r.samples = criterion->samples;
    }
    return r;
}

}  // namespace tetstream::bench
