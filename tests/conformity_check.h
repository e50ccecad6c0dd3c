// tetstream tests — Catch2 assertions over the independent conformity
// checker of mesh_check.h, for the core and the stream tests alike.
#pragma once

#include <catch2/catch.hpp>
#include <vector>

#include "mesh_check.h"

namespace tetstream::test {

inline void require_conforming(const ConformityReport& r) {
    INFO("leaves " << r.leaves << ", interior faces " << r.interior_faces << ", boundary faces " << r.boundary_faces);
    for (const auto& e : r.errors)
        UNSCOPED_INFO(e);
    REQUIRE(r.ok());
}

/// The leaves of `mesh` conform and fill it: their volume is the input's.
inline void require_conforming_and_filling(const TetMesh& mesh, const std::vector<Leaf>& leaves) {
    const ConformityReport r = check_tet_conformity(mesh, leaves);
    require_conforming(r);
    CHECK(r.leaf_volume == Approx(r.input_volume).epsilon(1e-12));
}

}  // namespace tetstream::test
