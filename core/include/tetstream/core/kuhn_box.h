// tetstream — a box of Kuhn tetrahedra, computed on demand.
//
// Each cell of an nx × ny × nz grid is cut into the six tetrahedra around its
// main diagonal (Kuhn / Freudenthal triangulation); all cells use the same
// diagonal direction, so the mesh is conforming. Nothing is stored: vertex
// positions and tetrahedra are functions of their index, so a box of billions
// of tetrahedra can be streamed.
//
// Jitter moves each interior vertex by up to `jitter` cell sizes per axis,
// boundary vertices only within their boundary face (or edge), from a hash of
// (seed, vertex index): deterministic and independent of traversal order.
// Jitter is limited to [0, 0.15] cell sizes. Orientation is affine in each
// vertex, so its minimum over all jitters is reached with every vertex at a
// corner of its jitter box; at 0.15 that minimum is 0.1 of the unjittered
// volume (tests/core_kuhn_box.cpp enumerates those corners), so no
// tetrahedron can invert or flatten.
#pragma once

#include <array>
#include <cstdint>

#include "tetstream/core/error.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/vertex.h"

namespace tetstream {

class KuhnBox {
public:
    struct Options {
        std::array<std::uint32_t, 3> cells{1, 1, 1};
        double jitter = 0.0;  ///< in cell sizes, [0, 0.15]
        std::uint64_t seed = 1;
        Vec3 origin{0.0, 0.0, 0.0};
        Vec3 extent{1.0, 1.0, 1.0};
    };

    /// Throws SettingError for zero cells, too many vertices for a
    /// 64-bit index, or jitter outside [0, 0.15].
    explicit KuhnBox(const Options& options);

    std::uint64_t vertex_count() const;
    std::uint64_t tet_count() const { return 6 * cell_count_; }
    std::uint64_t cell_count() const { return cell_count_; }

    /// Global index of grid vertex (i, j, k), i <= nx etc.
    std::uint64_t vertex_index(std::uint32_t i, std::uint32_t j, std::uint32_t k) const {
        return (static_cast<std::uint64_t>(k) * (o_.cells[1] + 1) + j) * (o_.cells[0] + 1) + i;
    }
    Vec3 vertex_position(std::uint64_t index) const;
    Vertex vertex(std::uint64_t index) const { return make_input_vertex(vertex_position(index), index); }

    /// Global vertex indices of tetrahedron t (< tet_count()), positively
    /// oriented. Tetrahedra 6c .. 6c+5 fill cell c (x fastest, then y, z).
    std::array<std::uint64_t, 4> tet(std::uint64_t t) const;
    std::array<Vertex, 4> tet_vertices(std::uint64_t t) const;

    /// Volume of the box.
    double volume() const { return o_.extent[0] * o_.extent[1] * o_.extent[2]; }
    const Options& options() const { return o_; }

private:
    Options o_;
    std::uint64_t cell_count_;
};

}  // namespace tetstream
