// tetstream benchmarks — the VTK peer on the grid workload.
#pragma once

#include <openvdb/openvdb.h>

#include "peer.h"

namespace tetstream::bench {

/// VTK 9's vtkStreamingTessellator on the sphere workload with phi sampled
/// from `grid` by a BoxSampler in world space at each midpoint VTK
/// evaluates (one thread), best of `repeat` runs, each after a call of
/// `before_each` (see run_vtk_streaming_tessellator). Defined only with the
/// peer.
PeerResult run_vtk_streaming_tessellator_grid(const SphereWorkload& w, const openvdb::DoubleGrid& grid,
                                              int max_subdivisions, int repeat,
                                              const std::function<void()>& before_each = {});

}  // namespace tetstream::bench
