// tetstream — marching tetrahedra: the iso-surface of the linear
// interpolant of a tetrahedron's four corner values.
//
// Ruprecht & Müller (1998), §4, extract surfaces from the refined
// tetrahedra; marching tetrahedra is the case table of that extraction
// (Doi & Koide 1991; Bloomenthal 1994). A corner is inside when its value
// is below the iso-value, so every corner is inside or out and an edge is
// cut exactly when its corners differ: 16 cases, of which the 14 cut ones
// make a triangle (one corner apart from the other three) or a quadrilateral
// (two and two). Whether an edge is cut is a function of that edge's two
// values alone, so two tetrahedra that share an edge agree on it, and two
// that share a face cut it along the same segment: the surface is closed
// wherever the mesh is conforming.
//
// Contract: iso_polygon(mask) gives the cut edges (kTetEdgeCorners
// numbering) in cyclic order, counter-clockwise seen from outside (the side
// of the values at or above the iso-value, where the normal points) when
// the tetrahedron is positively oriented. The table is computed at compile
// time from kTetFaceCorners and checked geometrically in
// tests/core_marching_tetrahedra.cpp. Thread safety: pure functions.
#pragma once

#include <array>
#include <bit>
#include <cstdint>

#include "tetstream/core/topology.h"

namespace tetstream {

/// The cut edges of one case: 0, 3 or 4 of them.
struct IsoPolygon {
    std::uint8_t count = 0;
    std::array<std::uint8_t, 4> edges{};
};

/// Bit i set: corner i is inside (value[i] < iso).
constexpr unsigned iso_inside_mask(const std::array<double, 4>& value, double iso) {
    unsigned mask = 0;
    for (int i = 0; i < 4; ++i)
        mask |= unsigned(value[i] < iso) << i;
    return mask;
}

namespace detail {

/// Parity of the permutation (a, b, c, d) of (0, 1, 2, 3): true if odd.
constexpr bool odd_permutation(std::array<int, 4> p) {
    bool odd = false;
    for (int i = 0; i < 4; ++i)
        for (int j = i + 1; j < 4; ++j)
            odd ^= p[i] > p[j];
    return odd;
}

constexpr IsoPolygon make_iso_polygon(unsigned mask) {
    IsoPolygon out;
    const int inside = std::popcount(mask);
    if (inside == 0 || inside == 4) return out;
    if (inside == 1 || inside == 3) {
        // The lone corner i: the cut is parallel to the face opposite it,
        // whose kTetFaceCorners order faces away from i (outward). With i
        // inside that is the outside's side; with i outside, reversed.
        const int i = std::countr_zero(inside == 1 ? mask : ~mask & 15u);
        const auto& f = kTetFaceCorners[i];
        out.count = 3;
        for (int k = 0; k < 3; ++k)
            out.edges[k] = static_cast<std::uint8_t>(tet_edge_of(i, f[inside == 1 ? k : 2 - k]));
        return out;
    }
    // Two inside (i < j), two outside (k < l): the quadrilateral through the
    // edges ik, il, jl, jk, which faces the outside when (i, j, k, l) is an
    // even permutation (as (0, 1, 2, 3) is), and the other way when odd.
    std::array<int, 2> in{}, outs{};
    int ni = 0, no = 0;
    for (int c = 0; c < 4; ++c)
        (mask >> c & 1u ? in[ni++] : outs[no++]) = c;
    std::array<std::uint8_t, 4> e{
        static_cast<std::uint8_t>(tet_edge_of(in[0], outs[0])), static_cast<std::uint8_t>(tet_edge_of(in[0], outs[1])),
        static_cast<std::uint8_t>(tet_edge_of(in[1], outs[1])), static_cast<std::uint8_t>(tet_edge_of(in[1], outs[0]))};
    if (odd_permutation({in[0], in[1], outs[0], outs[1]})) e = {e[3], e[2], e[1], e[0]};
    out.count = 4;
    out.edges = e;
    return out;
}

constexpr std::array<IsoPolygon, 16> make_iso_table() {
    std::array<IsoPolygon, 16> t{};
    for (unsigned m = 0; m < 16; ++m)
        t[m] = make_iso_polygon(m);
    return t;
}

}  // namespace detail

inline constexpr std::array<IsoPolygon, 16> kIsoPolygons = detail::make_iso_table();

constexpr const IsoPolygon& iso_polygon(unsigned mask) {
    return kIsoPolygons[mask & 15u];
}

/// Where on the edge from a (value fa) to b (value fb) the linear
/// interpolant takes the value iso: the fraction from a, in [0, 1] when iso
/// lies between fa and fb (exact at the ends). The caller passes the ends in
/// one canonical order, so both tetrahedra that cut an edge get one point.
constexpr double iso_fraction(double fa, double fb, double iso) {
    return (iso - fa) / (fb - fa);
}

}  // namespace tetstream
