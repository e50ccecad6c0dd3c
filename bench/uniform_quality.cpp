// tetstream-bench-quality: shape quality under repeated uniform refinement.
//
// Refines a tetrahedron uniformly (every edge split) to levels 1..L and
// prints, per level, the worst and mean radius ratio of the leaves, with the
// octahedron of configuration 6 cut along its shortest diagonal and along a
// fixed one. Markdown table on stdout (docs/algorithm.md shows it).
//
//   tetstream-bench-quality [--levels L]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "tetstream/core/refine.h"

using namespace tetstream;

namespace {

struct QualitySink {
    double worst = 1.0, sum = 0.0;
    std::uint64_t count = 0;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        const double q = radius_ratio(a.position, b.position, c.position, d.position);
        worst = q < worst ? q : worst;
        sum += q;
        ++count;
    }
};

QualitySink refine_uniformly(const std::array<Vertex, 4>& t, std::uint32_t level, OctahedronDiagonal diagonal) {
    RefineLimits limits;
    limits.max_level = level;
    limits.octahedron_diagonal = diagonal;
    TetRefiner refiner(limits);
    SplitAll all;
    QualitySink sink;
    refiner.refine(t, all, sink);
    return sink;
}

}  // namespace

int main(int argc, char** argv) {
    std::uint32_t levels = 5;
    if (argc == 3 && std::strcmp(argv[1], "--levels") == 0)
        levels = static_cast<std::uint32_t>(std::atoi(argv[2]));
    else if (argc != 1) {
        std::fprintf(stderr, "usage: tetstream-bench-quality [--levels L]\n");
        return 2;
    }
    const std::array<std::pair<const char*, std::array<Vec3, 4>>, 2> shapes{{
        {"regular", {{{0, 0, 0}, {1, 1, 0}, {0, 1, 1}, {1, 0, 1}}}},
        {"Kuhn (cube corner)", {{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {1, 1, 1}}}},
    }};
    for (const auto& [name, p] : shapes) {
        const std::array<Vertex, 4> t{make_input_vertex(p[0], 0), make_input_vertex(p[1], 1),
                                      make_input_vertex(p[2], 2), make_input_vertex(p[3], 3)};
        std::printf("\n%s tetrahedron, radius ratio of the leaves (1 = regular)\n\n", name);
        std::printf(
            "| level | leaves | worst, shortest diagonal | mean, shortest | worst, fixed diagonal | mean, fixed |\n");
        std::printf("|---|---|---|---|---|---|\n");
        std::printf("| 0 | 1 | %.4f | %.4f | %.4f | %.4f |\n", radius_ratio(p[0], p[1], p[2], p[3]),
                    radius_ratio(p[0], p[1], p[2], p[3]), radius_ratio(p[0], p[1], p[2], p[3]),
                    radius_ratio(p[0], p[1], p[2], p[3]));
        for (std::uint32_t level = 1; level <= levels; ++level) {
            const QualitySink s = refine_uniformly(t, level, OctahedronDiagonal::shortest);
            const QualitySink f = refine_uniformly(t, level, OctahedronDiagonal::first);
            std::printf("| %u | %llu | %.4f | %.4f | %.4f | %.4f |\n", level, static_cast<unsigned long long>(s.count),
                        s.worst, s.sum / double(s.count), f.worst, f.sum / double(f.count));
        }
    }
    return 0;
}
