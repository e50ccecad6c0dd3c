// tetstream gen box: a Kuhn box written brick by brick; see mesh_jobs.h.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "tetstream/core/kuhn_box.h"
#include "tetstream/stream/mesh_chunker.h"
#include "tetstream/stream/mesh_jobs.h"

namespace tetstream {

TetsSummary gen_box(const GenBoxOptions& o) {
    KuhnBox::Options box_options;
    box_options.cells = o.cells;
    box_options.jitter = o.jitter;
    box_options.seed = o.seed;
    const KuhnBox box(box_options);  // validates cells and jitter
    if (o.chunk_tets < 6) throw SettingError("a chunk must hold at least 6 tetrahedra (one cell)");
    // Cubic bricks of about chunk_tets / 6 cells: spatially coherent chunks.
    const auto edge = static_cast<std::uint32_t>(std::max(1.0, std::floor(std::cbrt(double(o.chunk_tets) / 6.0))));
    std::array<std::uint32_t, 3> brick{}, bricks{};
    for (int a = 0; a < 3; ++a) {
        brick[a] = std::min(edge, o.cells[a]);
        bricks[a] = (o.cells[a] + brick[a] - 1) / brick[a];
    }
    const std::uint64_t brick_count = std::uint64_t(bricks[0]) * bricks[1] * bricks[2];
    if (brick_count > (std::uint64_t(1) << 40)) throw SettingError("box has too many chunks");

    MeshChunkWriter out(o.output, o.generator, brick_count, o.progress, "gen box");
    const std::uint64_t nx = std::uint64_t(o.cells[0]) + 1, ny = std::uint64_t(o.cells[1]) + 1;
    for (std::uint64_t b = 0; b < brick_count; ++b) {
        const std::uint32_t bi = static_cast<std::uint32_t>(b % bricks[0]);
        const std::uint32_t bj = static_cast<std::uint32_t>((b / bricks[0]) % bricks[1]);
        const std::uint32_t bk = static_cast<std::uint32_t>(b / (std::uint64_t(bricks[0]) * bricks[1]));
        const std::array<std::uint32_t, 3> lo{bi * brick[0], bj * brick[1], bk * brick[2]};
        std::array<std::uint32_t, 3> hi{};
        for (int a = 0; a < 3; ++a)
            hi[a] = std::min(o.cells[a], lo[a] + brick[a]);
        const std::uint32_t vx = hi[0] - lo[0] + 1, vy = hi[1] - lo[1] + 1;
        out.begin_chunk();
        // The brick's vertices in x-fastest order: local number
        // ((k - lo z) vy + (j - lo y)) vx + (i - lo x).
        for (std::uint32_t k = lo[2]; k <= hi[2]; ++k)
            for (std::uint32_t j = lo[1]; j <= hi[1]; ++j)
                for (std::uint32_t i = lo[0]; i <= hi[0]; ++i)
                    out.add_vertex(box.vertex(box.vertex_index(i, j, k)));
        auto local = [&](std::uint64_t g) {
            const std::uint64_t i = g % nx, j = (g / nx) % ny, k = g / (nx * ny);
            return static_cast<std::uint32_t>(((k - lo[2]) * vy + (j - lo[1])) * vx + (i - lo[0]));
        };
        for (std::uint32_t k = lo[2]; k < hi[2]; ++k)
            for (std::uint32_t j = lo[1]; j < hi[1]; ++j)
                for (std::uint32_t i = lo[0]; i < hi[0]; ++i) {
                    const std::uint64_t cell = (std::uint64_t(k) * o.cells[1] + j) * o.cells[0] + i;
                    for (std::uint64_t p = 0; p < 6; ++p) {
                        const auto g = box.tet(6 * cell + p);
                        out.add_tet({local(g[0]), local(g[1]), local(g[2]), local(g[3])});
                    }
                }
        out.end_chunk();
    }
    return out.finish();
}

}  // namespace tetstream
