// tetstream-bench-engine: the depth-first engine alone, leaves to a counting
// sink, on the core benchmark workload:
//   jittered Kuhn box of 6·N³ tetrahedra (jitter 0.1 cells, seed 1),
//   sphere |x - (0.5, 0.5, 0.5)| = 0.3 as an analytic signed distance,
//   split iff |b - a| > h and (sign phi(a) != sign phi(b) or |phi(m)| < |b - a| / 2),
//   N = 40, h = 0.005, one thread.
// Reports leaves per second, edge decisions and criterion calls per leaf, best of
// --repeat runs, and the same for VTK's vtkStreamingTessellator in the same
// process when built with the peer (bench/CMakeLists.txt), its runs
// alternating with ours; then the breadth-first traversal of the paper's §2
// (BreadthFirstRefiner, over work blocks of 256 tetrahedra as the stream
// refines them), with a hash of its leaves in order against the
// depth-first engine's: the same leaves, or exit status 1.
//
//   tetstream-bench-engine [--cells N] [--h H] [--repeat R] [--edge-cache-bits B]
//                          [--vtk-max-subdivisions D] [--subset all|whole|split] [--no-peer]
//                          [--breadth-first-elements E]
// --subset times only the input tetrahedra that stay whole (whole) or only
// those that split (split), chosen by an untimed pass, for profiling where the
// time goes; VTK, if run, gets the same subset.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "tetstream/core/breadth_first.h"
#include "tetstream/core/refine.h"
#include "tetstream/criteria/analytic_sphere.h"
#include "workload.h"

using namespace tetstream;

namespace {

/// An order-sensitive hash of the leaves' corner keys: equal for the same
/// leaves in the same order.
struct HashingSink {
    std::uint64_t leaves = 0, hash = 0x9e3779b97f4a7c15ULL;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        ++leaves;
        for (const Vertex* v : {&a, &b, &c, &d})
            hash = detail::fmix64(hash ^ v->key.lo) + v->key.hi;
    }
};

/// The breadth-first row: best of `repeat` over blocks of 256 tetrahedra,
/// and the two traversals' leaf hashes (untimed runs). 1 if they differ.
int compare_breadth_first(const bench::SphereWorkload& workload, const std::vector<Vertex>& vertices,
                          AnalyticSphereCriterion& criterion, const RefineLimits& limits,
                          const BreadthFirstSettings& settings, int repeat) {
    constexpr std::size_t kBlock = 256;
    BreadthFirstRefiner breadth(limits, settings);
    double best = 1e300;
    const auto run = [&](auto& sink) {
        breadth.reset_counters();
        const auto start = std::chrono::steady_clock::now();
        for (std::size_t first = 0; first < workload.tets.size(); first += kBlock)
            breadth.refine(
                vertices.data(), std::min(kBlock, workload.tets.size() - first),
                [&](std::size_t i) -> const std::array<std::uint32_t, 4>& { return workload.tets[first + i]; },
                criterion, sink, [](std::size_t) {}, corners_sampled);
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    for (int r = 0; r < repeat; ++r) {
        CountingTetSink sink;
        best = std::min(best, run(sink));
    }
    const RefineCounters c = breadth.counters();
    HashingSink bf, df;
    run(bf);
    TetRefiner depth(limits);
    for (const auto& t : workload.tets)
        depth.refine(vertices.data(), t, criterion, df, corners_sampled);
    std::printf("%-30s %12llu %10.4f %11.2f %15.3f %11.3f\n", "tetstream BreadthFirstRefiner",
                static_cast<unsigned long long>(c.leaves), best, double(c.leaves) / best * 1e-6,
                double(c.decisions) / double(c.leaves), double(c.evaluations) / double(c.leaves));
    std::printf(
        "breadth-first: blocks of %zu, budget %u elements (most held %u, %llu refined depth-first); leaves %s "
        "the depth-first engine's (hash %016llx)\n",
        kBlock, settings.max_elements, c.max_elements, static_cast<unsigned long long>(c.depth_first_elements),
        bf.hash == df.hash && bf.leaves == df.leaves ? "are, in order," : "DIFFER from",
        static_cast<unsigned long long>(bf.hash));
    return bf.hash == df.hash && bf.leaves == df.leaves ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
    std::uint32_t cells = 40;
    double h = 0.005;
    int repeat = 5;
    int vtk_max_subdivisions = 10;
    bool run_peer = true;
    std::string subset = "all";
    RefineLimits limits;
    BreadthFirstSettings breadth;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> const char* {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "tetstream-bench-engine: %s needs a value\n", a.c_str());
                std::exit(2);
            }
            return argv[++i];
        };
        if (a == "--cells")
            cells = static_cast<std::uint32_t>(std::atoi(value()));
        else if (a == "--h")
            h = std::atof(value());
        else if (a == "--repeat")
            repeat = std::atoi(value());
        else if (a == "--vtk-max-subdivisions")
            vtk_max_subdivisions = std::atoi(value());
        else if (a == "--no-peer")
            run_peer = false;
        else if (a == "--subset")
            subset = value();
        else if (a == "--edge-cache-bits")
            limits.edge_cache_bits = static_cast<std::uint32_t>(std::atoi(value()));
        else if (a == "--breadth-first-elements")
            breadth.max_elements = static_cast<std::uint32_t>(std::atoi(value()));
        else {
            std::fprintf(stderr,
                         "usage: tetstream-bench-engine [--cells N] [--h H] [--repeat R] "
                         "[--edge-cache-bits B] [--vtk-max-subdivisions D] [--subset all|whole|split] [--no-peer] "
                         "[--breadth-first-elements E]\n");
            return 2;
        }
    }
    if (subset != "all" && subset != "whole" && subset != "split") {
        std::fprintf(stderr, "tetstream-bench-engine: --subset must be all, whole or split\n");
        return 2;
    }
    if (cells == 0 || !(h > 0.0) || repeat < 1) {
        std::fprintf(stderr, "tetstream-bench-engine: --cells, --h and --repeat must be positive\n");
        return 2;
    }

    // An indexed mesh, as a chunk holds it; each vertex is sampled once, as a
    // chunk's vertices are (refine(..., corners_sampled)).
    bench::SphereWorkload workload;
    std::vector<Vertex> vertices;
    bench::make_kuhn_workload(cells, h, workload, vertices);
    AnalyticSphereCriterion criterion(workload.center, workload.radius);
    limits.min_length = h;
    for (Vertex& v : vertices)
        criterion.sample(v);
    if (subset != "all") {
        TetRefiner classifier(limits);
        std::vector<std::array<std::uint32_t, 4>> kept;
        for (const auto& t : workload.tets) {
            CountingTetSink one;
            classifier.refine(vertices.data(), t, criterion, one, corners_sampled);
            if ((one.leaves == 1) == (subset == "whole")) kept.push_back(t);
        }
        workload.tets = std::move(kept);
    }
    std::printf(
        "workload: Kuhn box %u^3 x 6 = %llu tetrahedra (timed: %s, %llu), jitter 0.1, sphere r=0.3, h=%g, 1 thread, "
        "best of %d, edge cache bits %u (0: off)\n",
        cells, 6ull * cells * cells * cells, subset.c_str(), static_cast<unsigned long long>(workload.tets.size()), h,
        repeat, limits.edge_cache_bits);

    TetRefiner refiner(limits);
    double best = 1e300;
    RefineCounters counters;
    bool counted = true;
    auto run_once = [&] {
        refiner.reset_counters();
        CountingTetSink sink;
        const auto start = std::chrono::steady_clock::now();
        for (const auto& t : workload.tets)
            refiner.refine(vertices.data(), t, criterion, sink, corners_sampled);
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (s < best) best = s;
        counters = refiner.counters();
        counted = counted && sink.leaves == counters.leaves;
    };
#ifdef TETSTREAM_PEER_VTK
    // With the peer, our runs alternate with its runs (one each, `repeat`
    // times), so a spell of load on the host slows both sides rather than
    // one side's block of repetitions.
    bench::PeerResult vtk;
    if (run_peer)
        vtk = bench::run_vtk_streaming_tessellator(workload, vtk_max_subdivisions, repeat, nullptr, nullptr, run_once);
    else
#endif
        for (int r = 0; r < repeat; ++r)
            run_once();
    if (!counted) return 1;
    // "decisions": every edge decided, by the length and level rules or the
    // criterion; "calls": the criterion's answers, after the rules and the
    // edge cache (every edge, for a criterion deciding in pairs). VTK's
    // criterion applies every rule itself, so both are its calls.
    const double ours = double(counters.leaves) / best;
    std::printf("%-30s %12s %10s %11s %15s %11s\n", "implementation", "leaves", "seconds", "Mleaves/s",
                "decisions/leaf", "calls/leaf");
    std::printf("%-30s %12llu %10.4f %11.2f %15.3f %11.3f\n", "tetstream TetRefiner",
                static_cast<unsigned long long>(counters.leaves), best, ours * 1e-6,
                double(counters.decisions) / double(counters.leaves),
                double(counters.evaluations) / double(counters.leaves));
#ifdef TETSTREAM_PEER_VTK
    if (run_peer) {
        const double theirs = double(vtk.leaves) / vtk.seconds;
        std::printf("%-30s %12llu %10.4f %11.2f %15.3f %11.3f\n", vtk.name.c_str(),
                    static_cast<unsigned long long>(vtk.leaves), vtk.seconds, theirs * 1e-6,
                    double(vtk.evaluations) / double(vtk.leaves), double(vtk.evaluations) / double(vtk.leaves));
        std::printf("speed-up (leaves/s): %.2fx\n", ours / theirs);
    }
#else
    (void)run_peer;
    (void)vtk_max_subdivisions;
    std::printf("(VTK peer not built: install libvtk9-dev and reconfigure)\n");
#endif
    std::printf("splits %llu, midpoints %llu, edge cache hits %llu; deepest chain %u splits, stack %u, pool %u\n",
                static_cast<unsigned long long>(counters.splits), static_cast<unsigned long long>(counters.midpoints),
                static_cast<unsigned long long>(counters.cache_hits), counters.max_depth, counters.max_stack,
                counters.max_pool);
    return compare_breadth_first(workload, vertices, criterion, limits, breadth, repeat);
}
