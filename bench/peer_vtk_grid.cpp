// tetstream benchmarks — VTK's vtkStreamingTessellator with phi sampled from
// an OpenVDB grid by the same BoxSampler tetstream uses, once per evaluation
// that passes the length test (VTK's hook sees only the midpoint). The
// tessellator and its criterion are those of peer_vtk_streaming_tessellator.cpp.
#include <openvdb/tools/Interpolation.h>

#include <memory>

#include "peer_grid.h"

namespace tetstream::bench {

PeerResult run_vtk_streaming_tessellator_grid(const SphereWorkload& w, const openvdb::DoubleGrid& grid,
                                              int max_subdivisions, int repeat,
                                              const std::function<void()>& before_each) {
    using Sampler = openvdb::tools::GridSampler<openvdb::DoubleGrid::ConstAccessor, openvdb::tools::BoxSampler>;
    const auto accessor = std::make_unique<openvdb::DoubleGrid::ConstAccessor>(grid.getConstAccessor());
    const Sampler sampler(*accessor, grid.transform());
    const PhiSampler sample = [](const void* field, const double* x) {
        return static_cast<const Sampler*>(field)->wsSample(openvdb::Vec3d(x[0], x[1], x[2]));
    };
    return run_vtk_streaming_tessellator(w, max_subdivisions, repeat, sample, &sampler, before_each);
}

}  // namespace tetstream::bench
