// tetstream — matching the faces of one chunk by chunk-local vertex indices.
//
// Vertices are unique within a chunk (TetsWriter's pieces, PieceBuilder), so
// two tetrahedra of a chunk share a face exactly when the face has the same
// three local indices; a counting sort of the faces by their middle
// index finds the pairs without allocating per face. The first level of any
// out-of-core face matching: verify sends the faces left open to its
// cross-chunk map keyed by vertex keys, export numbers their vertices as the
// only ones another chunk can share, and a later tool (boundary extraction,
// shards' seams) starts from the same open faces.
//
// Contract: match_chunk_faces(chunk, scratch, open, error, interior) calls
// open(tet, face, odd) once for each face no other tetrahedron of the chunk
// holds (odd: its corners, sorted by local index, are an odd permutation of
// the face's own order; a twin in another chunk has the other parity),
// error(message) for a face held on the same side twice or by three
// tetrahedra, and adds the matched pairs to `interior`. Open faces come in
// an order that is a function of the chunk alone. Thread safety: no shared
// state; calls at once on different chunks need a scratch each.
#pragma once

#include <algorithm>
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

/// A tetrahedron's four local indices in increasing order, by a branchless
/// sorting network (the order of a leaf's indices is random, so a branch a
/// comparison would be mispredicted half the time). Each sorted slot keeps
/// the corner it came from in its low two bits.
struct SortedCorners {
    std::array<std::uint32_t, 4> key;  ///< index << 2 | corner
    std::uint32_t odd;                 ///< parity of the sorting permutation

    /// The face opposite sorted slot i (the face of corner(i)), sorted.
    std::array<std::uint32_t, 3> face(int i) const {
        static constexpr std::uint8_t kOthers[4][3] = {{1, 2, 3}, {0, 2, 3}, {0, 1, 3}, {0, 1, 2}};
        return {key[kOthers[i][0]] >> 2, key[kOthers[i][1]] >> 2, key[kOthers[i][2]] >> 2};
    }
    std::uint32_t corner(int i) const { return key[i] & 3u; }
    /// The parity of sorting that face's own corners (kTetFaceCorners):
    /// corner f followed by its face is an even permutation of the
    /// tetrahedron's, so sorting it costs the tetrahedron's parity, of
    /// which moving f to its slot i took i transpositions.
    std::uint32_t face_odd(int i) const { return (odd ^ std::uint32_t(i)) & 1u; }
};

inline SortedCorners sort_corners(const std::array<std::uint32_t, 4>& v) {
    SortedCorners s{{v[0] << 2, v[1] << 2 | 1u, v[2] << 2 | 2u, v[3] << 2 | 3u}, 0};
    const auto exchange = [&s](int a, int b) {
        const std::uint32_t x = s.key[a], y = s.key[b];
        s.odd ^= std::uint32_t(x > y);
        s.key[a] = std::min(x, y);
        s.key[b] = std::max(x, y);
    };
    exchange(0, 1);
    exchange(2, 3);
    exchange(0, 2);
    exchange(1, 3);
    exchange(1, 2);
    return s;
}

}  // namespace detail

/// Scratch memory of match_chunk_faces, kept from chunk to chunk so that a
/// chunk's matching allocates nothing once the buffers have grown (one per
/// thread: a caller-owned buffer, never shared).
struct FaceMatchScratch {
    struct Face {
        std::uint64_t upper;  ///< the smallest and the largest local index, a << 30 | c
        std::uint32_t id;     ///< tet << 3 | face << 1 | odd
    };
    std::vector<std::uint32_t> start;             ///< bucket bounds (eight buckets a vertex)
    std::vector<Face> faces;                      ///< every face of the chunk, grouped into the buckets
    std::vector<detail::SortedCorners> sorted;    ///< each tetrahedron's, from the counting pass to the filling
};

/// The in-chunk level of face matching, shared by the leaf and the input
/// passes: calls `open(tet, face, odd)` for each face left unmatched in the
/// chunk and `error(msg)` for a face seen with the same orientation twice
/// or more than twice.
///
/// Why buckets and not a hash table: a face's twin has the same middle
/// vertex, so a counting sort of the faces by that vertex (and 3 bits of the
/// others) puts every pair in one bucket of a few faces, sorted in cache. The leaves of a chunk
/// come depth-first and their vertices are numbered as they appear, so the
/// counting sort's writes stay close together; a hash table's probes go all
/// over a table of 8 slots a tetrahedron, a cache miss each.
///
/// match_tet_faces takes the tetrahedra as a list over `vertex_count` local
/// vertices: all of a chunk's (match_chunk_faces, below), or some of them,
/// among which a face left open is open in the chunk or shared with one of
/// the others (the iso-surface matches only the leaves it cuts: every leaf
/// around a cut edge is cut). `open` gets indices into the list.
template <class Open, class Error>
void match_tet_faces(std::size_t vertex_count, const std::vector<TetRecord>& tet_records, FaceMatchScratch& scratch,
                     Open&& open, Error&& error, std::uint64_t& interior) {
    using Face = FaceMatchScratch::Face;
    static_assert(kMaxChunkVertices <= std::uint64_t(1) << 30 && kMaxChunkTets <= std::uint64_t(1) << 29);
    const auto tets = static_cast<std::uint32_t>(tet_records.size());
    std::vector<std::uint32_t>& start = scratch.start;
    std::vector<Face>& faces = scratch.faces;
    // A face's bucket: its middle local index and 3 bits of the other two,
    // the same for both twins; eight buckets a vertex keep them a few faces
    // each. Counted at start[b + 2], so that after the prefix sum
    // start[b + 1] is bucket b's first slot and filling advances it to
    // bucket b's end.
    const auto bucket = [](const std::array<std::uint32_t, 3>& v) {
        return std::size_t(v[1]) << 3 | ((v[0] ^ v[2]) & 7u);
    };
    start.assign((vertex_count << 3) + 2, 0);
    scratch.sorted.resize(tets);
    for (std::uint32_t t = 0; t < tets; ++t) {
        const detail::SortedCorners s = scratch.sorted[t] = detail::sort_corners(tet_records[t].v);
        for (int i = 0; i < 4; ++i)
            ++start[bucket(s.face(i)) + 2];
    }
    for (std::size_t a = 2; a < start.size(); ++a)
        start[a] += start[a - 1];
    faces.resize(std::size_t(4) * tets);
    for (std::uint32_t t = 0; t < tets; ++t) {
        const detail::SortedCorners& s = scratch.sorted[t];
        for (int i = 0; i < 4; ++i) {
            const std::array<std::uint32_t, 3> v = s.face(i);
            faces[start[bucket(v) + 1]++] =
                Face{std::uint64_t(v[0]) << 30 | v[2], t << 3 | s.corner(i) << 1 | s.face_odd(i)};
        }
    }
    const auto by_upper = [](const Face& x, const Face& y) { return x.upper < y.upper; };
    for (std::size_t a = 0; a + 1 < start.size(); ++a) {
        Face* first = faces.data() + start[a];
        Face* const last = faces.data() + start[a + 1];
        // Most buckets hold one pair of twins: settled without the sort.
        if (last - first == 2 && first->upper == first[1].upper && ((first->id ^ first[1].id) & 1u)) {
            ++interior;
            continue;
        }
        if (last - first > 16)
            std::sort(first, last, by_upper);
        else
            for (Face* i = first + 1; i < last; ++i)  // insertion sort: a bucket is small
                for (Face* j = i; j > first && j->upper < j[-1].upper; --j)
                    std::swap(*j, j[-1]);
        while (first != last) {
            Face* run = first + 1;
            while (run != last && run->upper == first->upper)
                ++run;
            if (run - first == 1) {
                open(first->id >> 3, static_cast<std::uint8_t>(first->id >> 1 & 3u), (first->id & 1u) != 0);
            } else if (run - first == 2 && ((first->id ^ first[1].id) & 1u)) {
                ++interior;
            } else {
                const bool same_side = run - first == 2;
                error("leaves " + std::to_string(first->id >> 3) + " and " + std::to_string(first[1].id >> 3) +
                      " share face " + std::to_string(first[1].id >> 1 & 3u) + " of the latter " +
                      (same_side ? "on the same side (one of them is inverted or the face is duplicated)"
                                 : run - first == 3 ? "with a third leaf (non-manifold)"
                                                    : "with " + std::to_string(run - first - 2) +
                                                          " more leaves (non-manifold)"));
            }
            first = run;
        }
    }
}

/// match_tet_faces over every tetrahedron of the chunk.
template <class Open, class Error>
void match_chunk_faces(const ChunkData& c, FaceMatchScratch& scratch, Open&& open, Error&& error,
                       std::uint64_t& interior) {
    match_tet_faces(c.vertices.size(), c.tets, scratch, open, error, interior);
}

}  // namespace tetstream
