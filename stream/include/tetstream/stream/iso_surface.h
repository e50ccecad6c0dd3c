// tetstream — the iso-surface of a vertex attribute over the leaves of a
// .tets file (or dataset), out of core: `tetstream surface`.
//
// Ruprecht & Müller (1998), §4: surfaces are extracted from the refined
// tetrahedra, and smoothing, if any, is applied to the triangles rather
// than the tetrahedra. Each leaf is cut by marching tetrahedra
// (core/marching_tetrahedra.h) through the linear interpolant of its
// corners' values. A cut edge gets one point, made from the edge's two
// corners taken in key order (so bit-identical in every leaf and every
// chunk that holds the edge) and known by the key of that pair: the points
// of a chunk are interned by it, and those that another chunk can hold (on
// an edge of a face the chunk leaves open, face_matching.h) are numbered
// once through a map of the seams (as export numbers vertices,
// vertex_numbering.h). So the surface is closed wherever the leaves conform
// and the level set does not leave the mesh: every edge in two triangles,
// every shared point one point.
//
// Memory: the chunks in flight (chunk_pipeline.h) and the map of seam
// points (about 60 bytes a point on a chunk's seam that the surface cuts);
// the output goes through SurfaceWriter's spools (surface_writer.h). With
// smoothing the surface itself is held (about 260 bytes a point, with its graph), as
// smoothing needs every point's neighbours: the surface, not the volume.
//
// Contract: extract_iso_surface(options) writes options.output (under its
// name only when complete) and returns the counts. Bad input is an error
// naming the file and the place: FormatError for a damaged file, a
// non-finite value or two points with one key; SettingError for an
// attribute the file does not have, a non-finite iso-value, an output
// format SurfaceWriter does not write. The output is the same for any
// number of threads (points numbered in chunk order, first seen first).
// Thread safety: no shared state between calls.
#pragma once

#include <cstdint>
#include <string>

#include "tetstream/stream/progress.h"

namespace tetstream {

struct IsoSurfaceOptions {
    std::string input;      ///< leaves (.tets) or a dataset directory
    std::string output;     ///< .stl, .obj, .ply or .vtp (surface_writer.h)
    std::string attribute;  ///< the vertex attribute whose level set is taken; empty: the file's first
    double iso = 0.0;
    /// Taubin (lambda 0.5, mu -0.53) iterations over the triangles: each a
    /// Laplacian step and an inflating one, so the surface is smoothed
    /// without shrinking. Points on the surface's rim (where it meets the
    /// mesh's boundary) stay. 0: the points as cut.
    unsigned smooth_iterations = 0;
    std::string generator;      ///< written in the output's header, where the format has one
    ProgressCallback progress;  ///< empty: silent (progress.h)
    unsigned threads = 0;       ///< 0: every core (chunk_pipeline.h)
};

struct IsoSurfaceReport {
    std::uint64_t leaves = 0;
    std::uint64_t cut_leaves = 0;  ///< leaves the level set passes through
    std::uint64_t points = 0;
    std::uint64_t triangles = 0;
    std::uint64_t shared_points = 0;  ///< points found again in a later chunk (numbered once)
    std::uint64_t peak_seam_map = 0;  ///< entries of the map of seam points at its largest
    std::uint32_t attribute = 0;      ///< the attribute's number in the file
    std::string attribute_name;
    double value_min = 0.0, value_max = 0.0;  ///< of the attribute over the leaves' vertices
    /// With smoothing only (the surface is then in memory): edges in one
    /// triangle (the rim) and in three or more (none where the leaves
    /// conform).
    bool edges_counted = false;
    std::uint64_t open_edges = 0, non_manifold_edges = 0;
    unsigned threads = 0;
};

IsoSurfaceReport extract_iso_surface(const IsoSurfaceOptions& options);

}  // namespace tetstream
