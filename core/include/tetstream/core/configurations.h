// tetstream — the configurations of split patterns (Ruprecht & Müller 1998,
// Theorem 1).
//
// Relabelling the corners of a tetrahedron permutes its edges; split masks
// related by such a permutation need the same subdivision up to relabelling.
// Under all 24 permutations (S4) the 64 masks fall into 11 configurations;
// under the 12 rotations (even permutations) into 12, since configuration 3c
// (a path of three edges) is chiral.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <string_view>

#include "tetstream/core/topology.h"

namespace tetstream {

/// The mask obtained by relabelling corner i as perm[i].
constexpr unsigned permute_mask(unsigned mask, const std::array<int, 4>& perm) {
    unsigned out = 0;
    for (int e = 0; e < 6; ++e)
        if (mask >> e & 1u) out |= 1u << tet_edge_of(perm[kTetEdgeCorners[e][0]], perm[kTetEdgeCorners[e][1]]);
    return out;
}

/// Name of the configuration of a split mask: "0", "1", "2a" (two edges with
/// a common corner), "2b" (two opposite edges), "3a" (a face's three edges),
/// "3b" (three edges at a corner), "3c" (a path of three edges), "4a" (the
/// two unsplit edges share a corner), "4b" (the unsplit edges are opposite),
/// "5", "6".
constexpr std::string_view configuration_name(unsigned mask) {
    auto share_corner = [](unsigned two_edges) {
        int count[4] = {0, 0, 0, 0};
        for (int e = 0; e < 6; ++e)
            if (two_edges >> e & 1u) {
                ++count[kTetEdgeCorners[e][0]];
                ++count[kTetEdgeCorners[e][1]];
            }
        return count[0] == 2 || count[1] == 2 || count[2] == 2 || count[3] == 2;
    };
    const int n = std::popcount(mask & 63u);
    switch (n) {
        case 0:
            return "0";
        case 1:
            return "1";
        case 2:
            return share_corner(mask) ? "2a" : "2b";
        case 3: {
            for (int f = 0; f < 4; ++f)
                if ((mask & 63u) == tet_face_edge_mask(f)) return "3a";
            int count[4] = {0, 0, 0, 0};
            for (int e = 0; e < 6; ++e)
                if (mask >> e & 1u) {
                    ++count[kTetEdgeCorners[e][0]];
                    ++count[kTetEdgeCorners[e][1]];
                }
            for (int c : count)
                if (c == 3) return "3b";
            return "3c";
        }
        case 4:
            return share_corner(~mask & 63u) ? "4a" : "4b";
        case 5:
            return "5";
        default:
            return "6";
    }
}

}  // namespace tetstream
