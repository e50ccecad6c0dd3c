// tetstream demo: refine the built-in mesh with the built-in criterion.
#include "demo.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "tetstream/core/compensated_sum.h"
#include "tetstream/core/kuhn_box.h"
#include "tetstream/core/refine.h"
#include "tetstream/criteria/analytic_sphere.h"

namespace tetstream::cli {
namespace {

// Volume of the leaves, summed with compensation so millions of small terms
// add up to the last digits.
struct VolumeSink {
    CompensatedSum volume;
    std::uint64_t inverted = 0;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        const double v = signed_volume(a.position, b.position, c.position, d.position);
        if (!(v > 0.0)) ++inverted;
        volume.add(v);
    }
};

}  // namespace

int run_demo(const DemoOptions& o) {
    KuhnBox::Options box_options;
    box_options.cells = {o.cells, o.cells, o.cells};
    box_options.jitter = o.jitter;
    box_options.seed = o.seed;
    const KuhnBox box(box_options);
    AnalyticSphereCriterion criterion({0.5, 0.5, 0.5}, 0.3);
    RefineLimits limits;
    limits.max_level = o.max_level;
    limits.min_length = o.min_length;
    TetRefiner refiner(limits);
    VolumeSink sink;

    std::printf("tetstream demo: Kuhn box %ux%ux%u (%llu tetrahedra, jitter %g, seed %llu)\n", o.cells, o.cells,
                o.cells, static_cast<unsigned long long>(box.tet_count()), o.jitter,
                static_cast<unsigned long long>(o.seed));
    std::printf(
        "  criterion: sphere |x - (0.5,0.5,0.5)| = 0.3, split iff |b-a| > %g and (sign change or "
        "|phi(m)| < |b-a|/2), max level %u\n",
        o.min_length, o.max_level);
    const auto start = std::chrono::steady_clock::now();
    for (std::uint64_t t = 0; t < box.tet_count(); ++t)
        refiner.refine(box.tet_vertices(t), criterion, sink);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    const RefineCounters& c = refiner.counters();
    const double volume = sink.volume.value();
    const double relative_error = std::fabs(volume - box.volume()) / box.volume();
    std::printf("  leaves             %llu\n", static_cast<unsigned long long>(c.leaves));
    std::printf("  splits             %llu\n", static_cast<unsigned long long>(c.splits));
    std::printf("  per leaf           %.3f edge decisions, %.3f criterion calls\n",
                double(c.decisions) / double(c.leaves), double(c.evaluations) / double(c.leaves));
    std::printf("  deepest chain      %u splits (bound %u), stack %u of %u, pool %u of %u\n", c.max_depth,
                tet_depth_bound(o.max_level), c.max_stack, refiner.stack_capacity(), c.max_pool,
                refiner.pool_capacity());
    std::printf("  volume             box %.15f  leaves %.15f  relative error %.2e\n", box.volume(), volume,
                relative_error);
    std::printf("  inverted leaves    %llu\n", static_cast<unsigned long long>(sink.inverted));
    std::printf("  time               %.3f s, %.2f million leaves/s (1 thread, box generation included)\n", seconds,
                double(c.leaves) / seconds * 1e-6);
    const bool ok = relative_error < 1e-12 && sink.inverted == 0;
    std::printf("%s\n", ok ? "demo: OK" : "demo: FAILED (volume or orientation check)");
    return ok ? 0 : 1;
}

}  // namespace tetstream::cli
