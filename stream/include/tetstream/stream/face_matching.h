// tetstream — matching the faces of one chunk by chunk-local vertex indices.
//
// Vertices are unique within a chunk (TetsWriter's pieces, PieceBuilder), so
// two tetrahedra of a chunk share a face exactly when the face has the same
// three local indices; a flat open-addressing table over 8x the tetrahedron
// count finds the pairs without allocating per face. The first level of any
// out-of-core face matching: verify sends the faces left open to its
// cross-chunk map keyed by vertex keys, export numbers their vertices as the
// only ones another chunk can share, and a later tool (boundary extraction,
// shards' seams) starts from the same open faces.
//
// Contract: match_chunk_faces(chunk, open, error, interior) calls
// open(tet, face, odd) once for each face no other tetrahedron of the chunk
// holds (odd: its corners, sorted by local index, are an odd permutation of
// the face's own order; a twin in another chunk has the other parity),
// error(message) for a face held on the same side twice or by three
// tetrahedra, and adds the matched pairs to `interior`. Open faces come in
// table order, a function of the chunk alone. Thread safety: none needed (no
// shared state); one call per chunk, from any thread.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "tetstream/core/topology.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream {
namespace detail {

/// Sorts three items, returning the parity of the permutation (true: odd).
template <class T, class Less>
bool sort3(std::array<T, 3>& a, Less less) {
    bool odd = false;
    if (less(a[1], a[0])) std::swap(a[0], a[1]), odd = !odd;
    if (less(a[2], a[1])) std::swap(a[1], a[2]), odd = !odd;
    if (less(a[1], a[0])) std::swap(a[0], a[1]), odd = !odd;
    return odd;
}

}  // namespace detail

/// The in-chunk level of face matching, shared by the leaf and the input
/// passes: calls `open(tet, face, sorted_local, odd)` for each face left
/// unmatched in the chunk and `error(msg)` for a face seen with the same
/// orientation twice or more than twice.
template <class Open, class Error>
void match_chunk_faces(const ChunkData& c, Open&& open, Error&& error, std::uint64_t& interior) {
    struct Slot {
        std::array<std::uint32_t, 3> v;
        std::uint32_t tet;  // 0xFFFFFFFF: empty
        std::uint8_t face;
        bool odd;
        std::uint8_t count;
    };
    std::size_t size = 16;
    while (size < 8 * c.tets.size())
        size *= 2;
    std::vector<Slot> table(size, Slot{{0, 0, 0}, 0xFFFFFFFFu, 0, false, 0});
    const std::size_t mask = size - 1;
    for (std::uint32_t t = 0; t < c.tets.size(); ++t)
        for (std::uint8_t f = 0; f < 4; ++f) {
            std::array<std::uint32_t, 3> v{c.tets[t].v[kTetFaceCorners[f][0]], c.tets[t].v[kTetFaceCorners[f][1]],
                                           c.tets[t].v[kTetFaceCorners[f][2]]};
            const bool odd = detail::sort3(v, std::less<>());
            std::size_t i = (v[0] * 0x9e3779b1u ^ v[1] * 0x85ebca6bu ^ v[2] * 0xc2b2ae35u) & mask;
            while (table[i].tet != 0xFFFFFFFFu && table[i].v != v)
                i = (i + 1) & mask;
            Slot& s = table[i];
            if (s.tet == 0xFFFFFFFFu) {
                s = {v, t, f, odd, 1};
                continue;
            }
            if (s.count == 1 && s.odd != odd) {
                s.count = 2;
                ++interior;
            } else {
                s.count = 3;
                error("leaves " + std::to_string(s.tet) + " and " + std::to_string(t) + " share face " +
                      std::to_string(f) + " of the latter " +
                      (s.odd == odd ? "on the same side (one of them is inverted or the face is duplicated)"
                                    : "with a third leaf (non-manifold)"));
            }
        }
    for (const Slot& s : table)
        if (s.tet != 0xFFFFFFFFu && s.count == 1) open(s.tet, s.face, s.odd);
}

}  // namespace tetstream
