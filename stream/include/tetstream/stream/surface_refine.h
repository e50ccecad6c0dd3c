// tetstream — refining a triangle surface by the paper's triangle rule.
//
// Ruprecht & Müller (1998), §2: the edge-based scheme for triangles, which
// the tetrahedron scheme builds on (core/triangle_templates.h,
// TriRefiner). A triangle whose edges the criterion splits is cut by the
// triangle rule and its children refined in turn; every decision is a
// function of one edge, so two triangles that share an edge split it alike
// and the refined surface has no crack: a closed surface stays closed, every
// edge in exactly two triangles (tested). The same criteria and limits as
// the tetrahedra's (refine_job.h): the built-in analytic sphere or grid
// rules, --min-length and the other edge rules.
//
// In memory: the input surface (surface_mesh.h reads it), and the refined
// surface as points and triangles, about 60 bytes a triangle plus 40 a
// point and 8 a point for each attribute; surfaces are small beside the
// volume meshes the stream layer keeps out of core. Triangles are refined
// in parallel in blocks of kSurfaceBlockTriangles; the points of each block
// are then numbered in block order, first seen first, so the output is the
// same for any thread count.
//
// Thread safety: the functions share no state; the criterion is copied once
// per thread.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "tetstream/core/refine.h"
#include "tetstream/stream/surface_mesh.h"
#include "tetstream/stream/surface_writer.h"

namespace tetstream {

class PreparedRefineJob;

/// A refined surface: points with their level and sampled attributes, and
/// triangles over them oriented as their input triangles.
struct RefinedSurface {
    std::vector<Vec3> points;
    std::vector<std::uint32_t> levels;
    std::uint32_t attribute_count = 0;
    std::vector<double> attributes;  ///< attribute_count values a point, point by point
    std::vector<std::array<std::uint32_t, 3>> triangles;
};

struct SurfaceRefineResult {
    RefinedSurface surface;
    RefineCounters counters;
    std::uint64_t input_points = 0;
    std::uint64_t input_triangles = 0;
    unsigned threads = 0;
    double seconds = 0.0;  ///< refining and numbering, without reading or writing
};

inline constexpr std::size_t kSurfaceBlockTriangles = 256;

/// Refines every triangle of `surface` with copies of `criterion` under
/// `limits`, on `threads` threads (0: all). `name` names the surface in
/// errors: a degenerate triangle (zero area) is a RefineError naming it and
/// the triangle, before any refinement. `attribute_count`: the values the
/// criterion samples into each vertex.
template <EdgeCriterion Criterion>
SurfaceRefineResult refine_surface(const SurfaceMesh& surface, const Criterion& criterion, const RefineLimits& limits,
                                   std::uint32_t attribute_count, unsigned threads, const std::string& name);

/// Writes a refined surface by the extension of `path` (SurfaceWriter,
/// surface_writer.h: .stl, .obj, .ply or .vtp, with the level and the
/// attributes where the format has room). The file appears under its name
/// only when complete. Throws SettingError for another extension, IoError.
void write_surface(const std::string& path, const RefinedSurface& surface,
                   const std::vector<std::string>& attribute_names, const std::string& generator);

/// A prepared job's criterion, limits and threads (refine_job.h) applied to
/// `surface` (read_surface), named `name` in errors. The job's input and
/// output are not used.
SurfaceRefineResult refine_surface_job(const PreparedRefineJob& job, const SurfaceMesh& surface,
                                       const std::string& name);

}  // namespace tetstream

#include "tetstream/stream/detail/surface_refine_impl.h"
