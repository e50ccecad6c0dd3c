// tetstream benchmarks — VTK's vtkStreamingTessellator with phi sampled from
// an OpenVDB grid. As in peer_vtk_streaming_tessellator.cpp, each vertex
// record carries sign(phi) and |x|^2, whose averages give the sign test and
// the edge length exactly; phi at the midpoint is sampled from the grid with
// the same BoxSampler tetstream uses, once per evaluation (VTK's hook sees
// only the midpoint).
#include <openvdb/tools/Interpolation.h>
#include <vtkEdgeSubdivisionCriterion.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkStreamingTessellator.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <vector>

#include "peer_grid.h"

namespace {

using Sampler = openvdb::tools::GridSampler<openvdb::DoubleGrid::ConstAccessor, openvdb::tools::BoxSampler>;

class GridEdgeCriterion : public vtkEdgeSubdivisionCriterion {
public:
    static GridEdgeCriterion* New();
    vtkTypeMacro(GridEdgeCriterion, vtkEdgeSubdivisionCriterion);

    double min_length2 = 0.0;
    std::uint64_t evaluations = 0;
    std::uint64_t samples = 0;
    const Sampler* sampler = nullptr;

    double phi(const double* x) const { return sampler->wsSample(openvdb::Vec3d(x[0], x[1], x[2])); }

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
    GridEdgeCriterion() = default;
};

vtkStandardNewMacro(GridEdgeCriterion);

std::uint64_t g_leaves = 0;

void count_tetrahedron(const double*, const double*, const double*, const double*, vtkEdgeSubdivisionCriterion*, void*,
                       const void*) {
    ++g_leaves;
}

}  // namespace

namespace tetstream::bench {

PeerResult run_vtk_streaming_tessellator_grid(const SphereWorkload& w, const openvdb::DoubleGrid& grid,
                                              int max_subdivisions, int repeat) {
    auto accessor = std::make_unique<openvdb::DoubleGrid::ConstAccessor>(grid.getConstAccessor());
    const Sampler sampler(*accessor, grid.transform());
    vtkNew<vtkStreamingTessellator> tessellator;
    vtkNew<GridEdgeCriterion> criterion;
    criterion->min_length2 = w.min_length * w.min_length;
    criterion->sampler = &sampler;
    tessellator->SetSubdivisionAlgorithm(criterion);
    tessellator->SetEmbeddingDimension(-1, 3);
    tessellator->SetFieldSize(-1, 2);
    tessellator->SetMaximumNumberOfSubdivisions(max_subdivisions);
    tessellator->SetTetrahedronCallback(count_tetrahedron);

    constexpr double kParametric[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    std::vector<std::array<double, 5>> vertex_record(w.vertices.size());
    for (std::size_t v = 0; v < w.vertices.size(); ++v) {
        const Vec3& x = w.vertices[v];
        vertex_record[v] = {x[0], x[1], x[2], criterion->phi(x.data()) < 0.0 ? -1.0 : 1.0,
                            x[0] * x[0] + x[1] * x[1] + x[2] * x[2]};
    }
    PeerResult r;
    r.name = "VTK vtkStreamingTessellator";
    r.seconds = 1e300;
    for (int rep = 0; rep < repeat; ++rep) {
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
        if (s < r.seconds) {
            r.seconds = s;
            r.leaves = g_leaves;
            r.evaluations = criterion->evaluations;
            r.samples = criterion->samples;
        }
    }
    return r;
}

}  // namespace tetstream::bench
