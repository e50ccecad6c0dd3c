// tetstream-bench-grid: the core benchmark's workload with phi sampled from
// an OpenVDB sphere level set (voxel h/2) instead of computed analytically:
//   jittered Kuhn box of 6·N³ tetrahedra (jitter 0.1, seed 1), the `surface`
//   criterion (split iff |b - a| > h and (sign phi(a) != sign phi(b) or
//   |phi(m)| < |b - a| / 2)), trilinear BoxSampler in world space, the band
//   widened to half the longest input edge; engine to a counting sink.
//   With --narrow-band, the same engine also runs on the grid as the refine
//   command reads it (three voxels each side, no widening; distances beyond
//   the band from BandExterior), in the same rounds: the engine's rate on
//   the product's own path, for the pipeline to be measured against.
// Reports leaves per second and grid samples per leaf on 1 and 2 threads,
// the leaf count against the analytic sphere, and VTK's vtkStreamingTessellator
// with the same grid and sampler in the same run when built with the peer;
// one-thread, two-thread and peer runs alternate, one each per round.
//
//   tetstream-bench-grid [--cells N] [--h H] [--repeat R] [--edge-cache-bits B] [--no-peer]
//                        [--narrow-band]
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "peer_grid.h"
#include "tetstream/core/refine.h"
#include "tetstream/criteria/analytic_sphere.h"
#include "tetstream/criteria/field_criterion.h"
#include "workload.h"

using namespace tetstream;

namespace {

struct Run {
    std::uint64_t leaves = 0, samples = 0, calls = 0, settled = 0;
    double seconds = 1e300;
};

constexpr const char* kUsage =
    "usage: tetstream-bench-grid [--cells N] [--h H] [--repeat R] [--edge-cache-bits B] [--no-peer] "
    "[--narrow-band]\n";

}  // namespace

int main(int argc, char** argv) {
    std::uint32_t cells = 40;
    double h = 0.005;
    int repeat = 3;
    bool peer = true, narrow_band = false;
    std::uint32_t edge_cache_bits = RefineLimits{}.edge_cache_bits;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--no-peer" || a == "--narrow-band") {
            (a == "--no-peer" ? peer : narrow_band) = a == "--narrow-band";
            continue;
        }
        if (i + 1 >= argc) {
            std::fputs(kUsage, stderr);
            return 2;
        }
        if (a == "--cells")
            cells = static_cast<std::uint32_t>(std::atoi(argv[++i]));
        else if (a == "--h")
            h = std::atof(argv[++i]);
        else if (a == "--repeat")
            repeat = std::atoi(argv[++i]);
        else if (a == "--edge-cache-bits")
            edge_cache_bits = static_cast<std::uint32_t>(std::atoi(argv[++i]));
        else {
            std::fputs(kUsage, stderr);
            return 2;
        }
    }
    bench::SphereWorkload workload;
    std::vector<Vertex> vertices;
    const double longest = bench::make_kuhn_workload(cells, h, workload, vertices);
    GridSet grids, narrow_grids;
    grids.add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, h / 2, 3.0, "phi"));
    narrow_grids.add(grids.fields()[0]);  // shares the grid until widen_band replaces grids' copy
    const auto widen_start = std::chrono::steady_clock::now();
    grids.widen_band(0, 0.5 * longest * (1 + 1e-6));
    const double widen_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - widen_start).count();
    const FieldPlan plan = plan_fields({parse_split_rule("surface@phi")}, grids);
    // Laid out once (the grid's bricks), copied for each worker, as the
    // refine job does.
    const auto layout_start = std::chrono::steady_clock::now();
    const FieldCriterion prototype(grids, plan);
    const double layout_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - layout_start).count();
    const BrickedGrid& bricks = *prototype.bricks(0);
    const auto narrow_start = std::chrono::steady_clock::now();
    const std::unique_ptr<const FieldCriterion> narrow_prototype =
        narrow_band ? std::make_unique<const FieldCriterion>(narrow_grids, plan) : nullptr;
    const double narrow_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - narrow_start).count();
    {
        // Each vertex sampled once before timing, as a chunk's vertices are in
        // the pipeline (refine(..., corners_sampled)); VTK's records likewise.
        FieldCriterion sampler(prototype);
        for (Vertex& v : vertices)
            sampler.sample(v);
    }
    std::printf(
        "workload: Kuhn box %u^3 x 6 = %llu tetrahedra, jitter 0.1, sphere level set r=0.3 voxel %g (band widened to "
        "%g in %.2f s; %zu bricks, %.1f MB, gradient bound %.4f, in %.2f s), h=%g, best of %d\n",
        cells, static_cast<unsigned long long>(workload.tets.size()), h / 2, grids.fields()[0].scalar->background(),
        widen_seconds, bricks.brick_count(), double(bricks.memory_bytes()) * 1e-6, bricks.gradient_bound() / (h / 2),
        layout_seconds, h, repeat);

    RefineLimits limits;
    limits.min_length = h;
    limits.edge_cache_bits = edge_cache_bits;
    // One timed run on `threads` threads, its workers made afresh.
    auto run = [&](unsigned threads, const FieldCriterion& criterion_prototype) {
        struct Worker {
            Worker(const RefineLimits& l, const FieldCriterion& c) : refiner(l), criterion(c) {}
            TetRefiner refiner;
            FieldCriterion criterion;
            CountingTetSink sink;
        };
        tbb::enumerable_thread_specific<Worker> workers([&] { return Worker(limits, criterion_prototype); });
        tbb::task_arena arena(static_cast<int>(threads));
        const auto start = std::chrono::steady_clock::now();
        arena.execute([&] {
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, workload.tets.size(), 2048),
                              [&](const tbb::blocked_range<std::size_t>& range) {
                                  Worker& w = workers.local();
                                  for (std::size_t t = range.begin(); t != range.end(); ++t) {
                                      w.refiner.refine(vertices.data(), workload.tets[t], w.criterion, w.sink,
                                                       corners_sampled);
                                  }
                              });
        });
        Run now;
        now.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        for (const Worker& w : workers) {
            now.leaves += w.sink.leaves;
            now.samples += w.criterion.samples();
            now.calls += w.refiner.counters().evaluations;
            now.settled += w.refiner.counters().settled;
        }
        return now;
    };
    // Rounds of one run on one thread and one on two (and, with the peer,
    // one of the peer's), `repeat` times, best of the rounds for each: a
    // spell of load on the host slows all of them, not the ratios.
    Run one, two, narrow_one, narrow_two;
    auto run_round = [&] {
        const Run r1 = run(1, prototype);
        if (r1.seconds < one.seconds) one = r1;
        const Run r2 = run(2, prototype);
        if (r2.seconds < two.seconds) two = r2;
        if (!narrow_prototype) return;
        const Run n1 = run(1, *narrow_prototype);
        if (n1.seconds < narrow_one.seconds) narrow_one = n1;
        const Run n2 = run(2, *narrow_prototype);
        if (n2.seconds < narrow_two.seconds) narrow_two = n2;
    };
#ifdef TETSTREAM_PEER_VTK
    bench::PeerResult vtk;
    if (peer)
        vtk = bench::run_vtk_streaming_tessellator_grid(workload, *grids.fields()[0].scalar, 10, repeat, run_round);
    else
#endif
        for (int r = 0; r < repeat; ++r)
            run_round();
    // The analytic sphere on the same workload, for the leaf count.
    std::uint64_t analytic_leaves = 0;
    {
        TetRefiner refiner(limits);
        AnalyticSphereCriterion sphere({0.5, 0.5, 0.5}, 0.3);
        CountingTetSink sink;
        for (const auto& c : workload.tets) {
            std::array<Vertex, 4> corners{vertices[c[0]], vertices[c[1]], vertices[c[2]], vertices[c[3]]};
            refiner.refine(corners, sphere, sink);
        }
        analytic_leaves = sink.leaves;
    }
    std::printf("%-34s %12s %9s %11s %14s %11s\n", "implementation", "leaves", "seconds", "Mleaves/s", "samples/leaf",
                "calls/leaf");
    auto row = [](const char* name, const Run& r) {
        std::printf("%-34s %12llu %9.4f %11.2f %14.3f %11.3f\n", name, static_cast<unsigned long long>(r.leaves),
                    r.seconds, double(r.leaves) / r.seconds * 1e-6, double(r.samples) / double(r.leaves),
                    double(r.calls) / double(r.leaves));
    };
    row("tetstream, 1 thread", one);
    row("tetstream, 2 threads", two);
    std::printf("2 threads / 1 thread: %.2fx; leaves vs the analytic sphere (%llu): %+.3f %%\n",
                one.seconds / two.seconds, static_cast<unsigned long long>(analytic_leaves),
                100.0 * (double(one.leaves) - double(analytic_leaves)) / double(analytic_leaves));
    std::printf("input tetrahedra settled whole (no edge asked): %.1f %%\n",
                100.0 * double(one.settled) / double(workload.tets.size()));
    if (narrow_prototype) {
        std::printf("narrow band (as refine reads the grid; bricks and band exterior laid out in %.2f s):\n",
                    narrow_seconds);
        row("tetstream narrow band, 1 thread", narrow_one);
        row("tetstream narrow band, 2 threads", narrow_two);
        std::printf("narrow band 2 threads / 1 thread: %.2fx; narrow / widened leaves: %+.3f %%\n",
                    narrow_one.seconds / narrow_two.seconds,
                    100.0 * (double(narrow_one.leaves) - double(one.leaves)) / double(one.leaves));
    }
#ifdef TETSTREAM_PEER_VTK
    if (!peer) return 0;
    Run v;
    v.leaves = vtk.leaves;
    v.seconds = vtk.seconds;
    v.samples = vtk.samples;
    v.calls = vtk.evaluations;
    row("VTK vtkStreamingTessellator, 1 thr", v);
    std::printf("speed-up over VTK on one thread (leaves/s): %.2fx\n",
                (double(one.leaves) / one.seconds) / (double(vtk.leaves) / vtk.seconds));
#else
    (void)peer;
    std::printf("(VTK peer not built: install libvtk9-dev and reconfigure)\n");
#endif
    return 0;
}
