// tetstream — Kuhn (Freudenthal) triangulation of a box; see kuhn_box.h.
#include "tetstream/core/kuhn_box.h"

#include <limits>
#include <stdexcept>
#include <string>

namespace tetstream {
namespace {

// The six permutations of the axes; tetrahedron p walks from corner 000 to
// 111 along axes perm[p][0], perm[p][1], perm[p][2]. Odd permutations give
// negative orientation and get their last two vertices swapped.
constexpr int kPerm[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};

double jitter_offset(std::uint64_t seed, std::uint64_t index, int axis) {
    const std::uint64_t h = detail::fmix64(detail::fmix64(seed * 0x9e3779b97f4a7c15ULL + index) + axis + 1);
    return (static_cast<double>(h >> 11) * 0x1.0p-53) * 2.0 - 1.0;  // [-1, 1)
}

}  // namespace

KuhnBox::KuhnBox(const Options& options) : o_(options) {
    for (int a = 0; a < 3; ++a) {
        if (o_.cells[a] == 0) throw SettingError("box needs at least one cell per axis");
        if (!(o_.extent[a] > 0.0)) throw SettingError("box extent must be positive");
    }
    if (!(o_.jitter >= 0.0 && o_.jitter <= 0.15))
        throw SettingError("jitter " + std::to_string(o_.jitter) + " is outside [0, 0.15] cell sizes");
    const double vertices = double(o_.cells[0] + 1.0) * (o_.cells[1] + 1.0) * (o_.cells[2] + 1.0);
    if (vertices > 0x1.0p62) throw SettingError("box has too many vertices for 64-bit indices");
    cell_count_ = std::uint64_t(o_.cells[0]) * o_.cells[1] * o_.cells[2];
}

std::uint64_t KuhnBox::vertex_count() const {
    return std::uint64_t(o_.cells[0] + 1) * (o_.cells[1] + 1) * (o_.cells[2] + 1);
}

Vec3 KuhnBox::vertex_position(std::uint64_t index) const {
    const std::uint64_t nx = o_.cells[0] + 1, ny = o_.cells[1] + 1;
    const std::uint64_t ijk[3] = {index % nx, (index / nx) % ny, index / (nx * ny)};
    Vec3 p;
    for (int a = 0; a < 3; ++a) {
        const double h = o_.extent[a] / o_.cells[a];
        double x = static_cast<double>(ijk[a]);
        if (o_.jitter > 0.0 && ijk[a] != 0 && ijk[a] != o_.cells[a]) x += o_.jitter * jitter_offset(o_.seed, index, a);
        // The last grid line is placed exactly, so the box is exactly its extent.
        p[a] = ijk[a] == o_.cells[a] ? o_.origin[a] + o_.extent[a] : o_.origin[a] + x * h;
    }
    return p;
}

std::array<std::uint64_t, 4> KuhnBox::tet(std::uint64_t t) const {
    const std::uint64_t cell = t / 6;
    const int p = static_cast<int>(t % 6);
    std::uint32_t c[3] = {static_cast<std::uint32_t>(cell % o_.cells[0]),
                          static_cast<std::uint32_t>((cell / o_.cells[0]) % o_.cells[1]),
                          static_cast<std::uint32_t>(cell / (std::uint64_t(o_.cells[0]) * o_.cells[1]))};
    std::array<std::uint64_t, 4> v;
    v[0] = vertex_index(c[0], c[1], c[2]);
    for (int s = 0; s < 3; ++s) {
        ++c[kPerm[p][s]];
        v[s + 1] = vertex_index(c[0], c[1], c[2]);
    }
    if (p >= 3) std::swap(v[2], v[3]);
    return v;
}

std::array<Vertex, 4> KuhnBox::tet_vertices(std::uint64_t t) const {
    const auto ids = tet(t);
    return {vertex(ids[0]), vertex(ids[1]), vertex(ids[2]), vertex(ids[3])};
}

}  // namespace tetstream
