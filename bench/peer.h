// tetstream benchmarks — the interface of an optional peer implementation.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "tetstream/core/geometry.h"

namespace tetstream::bench {

/// An indexed mesh, as a chunk of the stream holds it: each vertex once.
struct SphereWorkload {
    std::vector<Vec3> vertices;
    std::vector<std::array<std::uint32_t, 4>> tets;  ///< positive input tetrahedra
    Vec3 center{0.5, 0.5, 0.5};
    double radius = 0.3;
    double min_length = 0.005;
};

struct PeerResult {
    std::string name;
    std::uint64_t leaves = 0;
    std::uint64_t evaluations = 0;
    std::uint64_t samples = 0;  ///< grid samples (grid workload)
    double seconds = 0.0;       ///< best of the repetitions
};

/// phi at a point, read from `field` (a grid sampler); nullptr: the analytic sphere.
using PhiSampler = double (*)(const void* field, const double* x);

/// VTK 9's vtkStreamingTessellator on the workload (one thread), best of
/// `repeat` runs. `before_each`, if given, is called before each run,
/// outside its timing: a benchmark times its own run of the same workload
/// there, so the two alternate and a spell of load on the host slows both.
/// Defined only when built with the peer.
PeerResult run_vtk_streaming_tessellator(const SphereWorkload& w, int max_subdivisions, int repeat,
                                         PhiSampler sample = nullptr, const void* field = nullptr,
                                         const std::function<void()>& before_each = {});

}  // namespace tetstream::bench
