// tetstream — smoothing the leaves with the input's vertices and faces
// kept, out of core: `tetstream smooth`.
//
// Ruprecht & Müller (1998), §4, propose Laplacian smoothing as a
// post-process that leaves the initial points alone. Here each movable
// vertex moves toward the mean of its leaves' centroids (the star's
// centroid: each leaf lies in one chunk, so the sums gathered chunk by chunk
// count every leaf once), under three rules:
// - the vertices of the input tetrahedra, and every vertex on an edge of
//   its input tetrahedron, stay where they are, bit for bit;
// - a vertex on a face of its input tetrahedron moves only within that
//   face's plane, so each input tetrahedron's leaves still fill it exactly
//   (verify --input checks every one) and the boundary stays the input's;
// - a move is kept only if no leaf it touches becomes unsound (inverted or
//   flat, is_sound_tetrahedron) or drops below the worst of the leaves
//   that were around the vertices it moves: "smart" Laplacian smoothing. A
//   leaf never drops below a worst leaf already there, so the mesh's worst
//   leaf never gets worse.
//
// All moves of an iteration are tried at once (Jacobi), so no order or
// thread count changes the result. Which rule holds for a vertex, its
// star's sum and whether its move is kept must be the same in every chunk
// that holds it. A vertex no other chunk holds is settled inside its chunk.
// One on a face the chunk leaves open (face_matching.h), a seam vertex,
// gets its rule, its sums and its verdict through a map of the seams,
// merged in chunk order (as export numbers vertices). Each iteration is two
// passes:
// 1. the proposal: every candidate tried; a leaf that fails sends its
//    moving corners back (those off the seam first) and its neighbours are
//    tried again, until every leaf passes, and passes with each of its
//    moving seam corners moved or not, in every combination. A seam vertex
//    sent back by any chunk is fixed in all.
// 2. the application: the proposal's moves, less those seam vertices.
//    Every leaf passed the proposal in that combination too, so every leaf
//    passes (checked again), and the next stars are gathered.
// So a vertex's new position is computed from the same numbers everywhere,
// bit for bit, and the smoothed leaves conform as the input did.
//
// Memory: the chunks in flight, the map of seam vertices (about 100 bytes
// each), and scratch files beside the output: two of positions (24 bytes a
// vertex record) and two of flags (1 byte), given back at the end. The
// vertices' sampled attributes are carried as they are: they were sampled
// at the unsmoothed positions.
//
// Thread safety: no shared state between calls.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tetstream/stream/progress.h"

namespace tetstream {

struct SmoothOptions {
    std::string input;   ///< leaves (.tets) or a dataset directory
    std::string output;  ///< .tets
    unsigned iterations = 5;
    std::string generator;
    ProgressCallback progress;  ///< empty: silent (progress.h)
    unsigned threads = 0;       ///< 0: every core (chunk_pipeline.h)
};

/// Radius ratios of the leaves: the least, and the ratio 1 % and 50 % of
/// the leaves lie below (to within 0.8 %).
struct QualitySummary {
    double worst = 0.0, p1 = 0.0, median = 0.0;
};

struct SmoothReport {
    std::uint64_t leaves = 0;
    /// Distinct vertices by rule, counted on the first pass.
    std::uint64_t free_vertices = 0, face_vertices = 0, fixed_vertices = 0;
    std::vector<std::uint64_t> moved;      ///< vertices moved, each iteration
    std::vector<std::uint64_t> sent_back;  ///< moves sent back by the leaves' check, each iteration
    std::uint64_t passes = 0;              ///< over the leaves: 1 + 2 an iteration
    QualitySummary before, after;
    unsigned threads = 0;
};

SmoothReport smooth_mesh(const SmoothOptions& options);

}  // namespace tetstream
