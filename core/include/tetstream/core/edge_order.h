// tetstream — the strict total order on edges.
//
// Ruprecht & Müller (1998) §2 triangulate a face with two split edges from the
// midpoint of the longer one. "Longer" must be decided identically in both
// tetrahedra sharing the face and must never tie, or the two sides of the face
// could disagree (VTK resolves ties with a mid-face Steiner point). tetstream
// orders edges by squared length computed from canonically ordered endpoints,
// then by the endpoints' canonical keys, which is a strict total order: two
// distinct edges never compare equal. With a strict order every split pattern
// has a Steiner-free subdivision (docs/algorithm.md).
#pragma once

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "tetstream/core/geometry.h"
#include "tetstream/core/vertex.h"

namespace tetstream {

/// Squared length of edge (a, b). Bit-identical for (b, a) without sorting:
/// b - a is the exact negation of a - b, squares of negated values are equal,
/// and the sum is taken in fixed axis order (no contraction: -ffp-contract=off).
inline double squared_length(const Vertex& a, const Vertex& b) {
    return squared_distance(a.position, b.position);
}

#if defined(__SSE2__)
/// Coordinate k of v0 and of v1, in the low and high lanes of an SSE2 register.
inline __m128d position_lanes(const Vertex& v0, const Vertex& v1, int k) {
    return _mm_loadh_pd(_mm_load_sd(&v0.position[k]), &v1.position[k]);
}

/// squared_length(a0, b0) and squared_length(a1, b1) in the low and high
/// lanes: each lane does its operations in its order, so the bits are its
/// bits. For the engine's length rule and for criteria that decide two edges
/// at once (criterion.h).
[[gnu::always_inline]] inline __m128d squared_length_lanes(const Vertex& a0, const Vertex& b0, const Vertex& a1,
                                                           const Vertex& b1) {
    const __m128d dx = _mm_sub_pd(position_lanes(b0, b1, 0), position_lanes(a0, a1, 0));
    const __m128d dy = _mm_sub_pd(position_lanes(b0, b1, 1), position_lanes(a0, a1, 1));
    const __m128d dz = _mm_sub_pd(position_lanes(b0, b1, 2), position_lanes(a0, a1, 2));
    return _mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)), _mm_mul_pd(dz, dz));
}
#endif

/// The order key of an edge: squared length, then its endpoint keys sorted.
struct EdgeRank {
    double squared_length = 0.0;
    VertexKey lo{};
    VertexKey hi{};
};

inline EdgeRank edge_rank(const Vertex& a, const Vertex& b) {
    const bool a_first = a.key < b.key;
    return {squared_length(a, b), a_first ? a.key : b.key, a_first ? b.key : a.key};
}

/// Strict "shorter than": irreflexive, transitive, and total on distinct edges.
inline bool shorter(const EdgeRank& x, const EdgeRank& y) {
    if (x.squared_length != y.squared_length) return x.squared_length < y.squared_length;
    if (!(x.lo == y.lo)) return x.lo < y.lo;
    return x.hi < y.hi;
}

}  // namespace tetstream
