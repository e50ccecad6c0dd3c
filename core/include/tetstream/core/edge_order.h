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

#include "tetstream/core/geometry.h"
#include "tetstream/core/vertex.h"

namespace tetstream {

/// Squared length of edge (a, b). Bit-identical for (b, a) without sorting:
/// b - a is the exact negation of a - b, squares of negated values are equal,
/// and the sum is taken in fixed axis order (no contraction: -ffp-contract=off).
inline double squared_length(const Vertex& a, const Vertex& b) {
    const double dx = b.position[0] - a.position[0];
    const double dy = b.position[1] - a.position[1];
    const double dz = b.position[2] - a.position[2];
    return dx * dx + dy * dy + dz * dz;
}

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
