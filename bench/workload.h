// tetstream benchmarks — the core benchmark's input as an indexed mesh.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "peer.h"
#include "tetstream/core/edge_order.h"
#include "tetstream/core/kuhn_box.h"
#include "tetstream/core/topology.h"

namespace tetstream::bench {

/// The jittered Kuhn box of 6·N³ tetrahedra (jitter 0.1 cells, seed 1) as a
/// chunk of the stream holds it: each vertex once (`vertices`, not yet
/// sampled; `w.vertices` their positions for the peers) and the tetrahedra
/// as indices. Returns the longest edge.
inline double make_kuhn_workload(std::uint32_t cells, double h, SphereWorkload& w, std::vector<Vertex>& vertices) {
    KuhnBox::Options options;
    options.cells = {cells, cells, cells};
    options.jitter = 0.1;
    options.seed = 1;
    const KuhnBox box(options);
    w.min_length = h;
    vertices.resize(box.vertex_count());
    w.vertices.resize(box.vertex_count());
    for (std::uint64_t v = 0; v < box.vertex_count(); ++v) {
        vertices[v] = box.vertex(v);
        w.vertices[v] = vertices[v].position;
    }
    w.tets.resize(box.tet_count());
    double longest2 = 0.0;
    for (std::uint64_t t = 0; t < box.tet_count(); ++t) {
        const auto c = box.tet(t);
        for (int k = 0; k < 4; ++k)
            w.tets[t][k] = static_cast<std::uint32_t>(c[k]);
        for (const auto& e : kTetEdgeCorners)
            longest2 = std::max(longest2, squared_length(vertices[c[e[0]]], vertices[c[e[1]]]));
    }
    return std::sqrt(longest2);
}

}  // namespace tetstream::bench
