// tetstream — refine_surface's template (surface_refine.h, which includes
// this file last; not to be included alone): blocks of triangles refined
// on every thread, each block's points interned by key, then the blocks'
// points numbered in block order.
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <bit>
#include <chrono>

#include "tetstream/stream/chunk_pipeline.h"
#include "tetstream/stream/detail/key_index.h"

namespace tetstream::detail {

/// One block's refined triangles over its own points, first seen first.
struct SurfaceBlock {
    std::vector<Vertex> points;
    std::vector<std::array<std::uint32_t, 3>> triangles;
};

/// A leaf sink into a block, interning points by key.
struct SurfaceBlockSink {
    SurfaceBlock& block;
    KeyIndex& index;
    std::uint32_t intern(const Vertex& v) {
        bool fresh = false;
        const std::uint32_t i = index.find_or_add(v.key, static_cast<std::uint32_t>(block.points.size()), fresh);
        if (fresh) block.points.push_back(v);
        return i;
    }
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c) {
        block.triangles.push_back({intern(a), intern(b), intern(c)});
    }
};

template <class Criterion>
struct SurfaceWorker {
    TriRefiner refiner;
    Criterion criterion;
    KeyIndex index;
};

/// Throws RefineError naming `name` and the first triangle of zero area or
/// with a repeated corner: its neighbours would split the edges it cannot.
void check_surface_triangles(const SurfaceMesh& surface, const std::string& name);

/// The blocks' points numbered in block order, first seen first, and their
/// triangles renumbered; the blocks are emptied.
RefinedSurface merge_surface_blocks(std::vector<SurfaceBlock>& blocks, std::uint32_t attribute_count);

}  // namespace tetstream::detail

namespace tetstream {

template <EdgeCriterion Criterion>
SurfaceRefineResult refine_surface(const SurfaceMesh& surface, const Criterion& criterion, const RefineLimits& limits,
                                   std::uint32_t attribute_count, unsigned threads, const std::string& name) {
    detail::check_surface_triangles(surface, name);
    const auto start = std::chrono::steady_clock::now();
    const std::size_t n = surface.triangles.size();
    std::vector<detail::SurfaceBlock> blocks((n + kSurfaceBlockTriangles - 1) / kSurfaceBlockTriangles);
    tbb::enumerable_thread_specific<detail::SurfaceWorker<Criterion>> workers([&] {
        return detail::SurfaceWorker<Criterion>{TriRefiner(limits), criterion, {}};
    });
    SurfaceRefineResult result;
    result.threads = pipeline_threads(threads);
    const auto refine_block = [&](std::size_t b) {
        detail::SurfaceWorker<Criterion>& w = workers.local();
        w.index.clear();
        detail::SurfaceBlockSink sink{blocks[b], w.index};
        const std::size_t end = std::min(n, (b + 1) * kSurfaceBlockTriangles);
        for (std::size_t t = b * kSurfaceBlockTriangles; t < end; ++t) {
            std::array<Vertex, 3> corners;
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t p = surface.triangles[t][k];
                const auto& x = surface.points[p];
                corners[k] = make_input_vertex({x[0], x[1], x[2]}, p);
            }
            w.refiner.refine(corners, w.criterion, sink);
        }
    };
    tbb::task_arena arena(static_cast<int>(result.threads));
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size(), 1), [&](const auto& r) {
            for (std::size_t b = r.begin(); b != r.end(); ++b)
                refine_block(b);
        });
    });
    for (const detail::SurfaceWorker<Criterion>& w : workers)
        result.counters.merge(w.refiner.counters());
    result.surface = detail::merge_surface_blocks(blocks, attribute_count);
    result.input_points = surface.points.size();
    result.input_triangles = n;
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

}  // namespace tetstream
