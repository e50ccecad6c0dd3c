// tetstream — tetrahedron subdivision templates (Ruprecht & Müller 1998, §3).
//
// A tetrahedron with split mask M (bit e: edge e is split) is subdivided
// into children whose vertices are its corners and the midpoints of its split
// edges, never any other point. Each face is triangulated by the triangle
// rule (triangle_templates.h) from its own edges, which for a face with two
// split edges depends on which of the two is longer: one "diagonal bit" per
// face. The template is looked up by (mask, diagonal bits); for the full
// split (mask 63, configuration 6) the slot instead selects which of the
// three octahedron diagonals is cut (the engine picks the shortest).
//
// The table (tet_templates.inc) is produced by tet_template_generator.h, a
// search over all Steiner-free tetrahedralisations with the prescribed face
// triangulations, and committed; tests/core_tet_templates.cpp re-runs the
// generator and checks that the committed table is its output.
//
// Diagonal bit of face f (kTetFaceCorners/kTetFaceEdges order): set iff the
// face has exactly two split edges and the longer of them is the one that
// comes second in kTetFaceEdges[f].
#pragma once

#include "tetstream/core/tet_split_template.h"
#include "tetstream/core/tet_templates.inc"
