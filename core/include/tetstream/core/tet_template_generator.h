// tetstream — generator of the tetrahedron subdivision templates.
//
// For every split mask and face-diagonal assignment it enumerates every
// subdivision of the tetrahedron into positive tetrahedra on the corners and
// split-edge midpoints whose boundary is exactly the face triangulations the
// triangle rule prescribes, and picks one:
//   - configuration 6 (mask 63): one template per octahedron diagonal;
//   - otherwise the choice is free of conformity constraints (it is inside
//     the parent), and the generator keeps the subdivision whose worst child
//     has the best radius ratio on the regular tetrahedron, ties broken by the
//     lexicographically smallest child list: the same choice every time.
// Exactness: the reference tetrahedron has integer coordinates and all
// orientation and volume tests are exact integer arithmetic.
//
// Run by `tetstream-generate-templates` to write tet_templates.inc, and by the
// template test to check that file is current.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "tetstream/core/tet_split_template.h"

namespace tetstream {

using LocalTet = std::array<std::uint8_t, 4>;

/// Every valid subdivision for (mask, diagonal bits), each a sorted list of
/// positive children in tet-local points. Empty when none exists.
std::vector<std::vector<LocalTet>> enumerate_tet_subdivisions(unsigned mask, unsigned diagonal_bits);

/// Whether diagonal bit f may be set for this mask (face f has exactly two
/// split edges).
bool face_has_diagonal(unsigned mask, int face);

struct GeneratedTetTemplates {
    std::vector<TetSplitTemplate> templates;
    std::array<std::array<std::int16_t, 16>, 64> index{};
};

GeneratedTetTemplates generate_tet_templates();

/// The C++ text of tet_templates.inc for `generated`.
std::string format_tet_templates(const GeneratedTetTemplates& generated);

/// Fills new_edges and child_edge of a template from its children.
void derive_template_edges(TetSplitTemplate& t);

}  // namespace tetstream
