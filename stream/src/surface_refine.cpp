// tetstream refine-surface: the triangle rule over a surface file, and the
// surface writers (surface_refine.h).
#include "tetstream/stream/surface_refine.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "tetstream/core/geometry.h"
#include "tetstream/core/printable.h"
#include "tetstream/criteria/analytic_sphere.h"
#include "tetstream/criteria/field_criterion.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/refine_job.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream {
namespace detail {

void check_surface_triangles(const SurfaceMesh& surface, const std::string& name) {
    for (std::size_t t = 0; t < surface.triangles.size(); ++t) {
        const auto& tri = surface.triangles[t];
        Vec3 p[3];
        for (int k = 0; k < 3; ++k)
            p[k] = {surface.points[tri[k]][0], surface.points[tri[k]][1], surface.points[tri[k]][2]};
        if (triangle_area(p[0], p[1], p[2]) > 0.0) continue;
        throw RefineError(printable(name) + ": triangle " + std::to_string(t) + " (points " + std::to_string(tri[0]) +
                          ", " + std::to_string(tri[1]) + ", " + std::to_string(tri[2]) +
                          ") has zero area: its neighbours would split edges it cannot; remove it first");
    }
}

RefinedSurface merge_surface_blocks(std::vector<SurfaceBlock>& blocks, std::uint32_t attribute_count) {
    RefinedSurface out;
    out.attribute_count = attribute_count;
    KeyIndex index;
    std::vector<std::uint32_t> global;
    for (SurfaceBlock& b : blocks) {
        global.resize(b.points.size());
        for (std::size_t i = 0; i < b.points.size(); ++i) {
            const Vertex& v = b.points[i];
            bool fresh = false;
            global[i] = index.find_or_add(v.key, static_cast<std::uint32_t>(out.points.size()), fresh);
            if (!fresh) continue;
            out.points.push_back(v.position);
            out.levels.push_back(v.level);
            out.attributes.insert(out.attributes.end(), v.attributes.begin(), v.attributes.begin() + attribute_count);
        }
        for (const auto& t : b.triangles)
            out.triangles.push_back({global[t[0]], global[t[1]], global[t[2]]});
        b = SurfaceBlock{};
    }
    return out;
}

}  // namespace detail

void write_surface(const std::string& path, const RefinedSurface& surface,
                   const std::vector<std::string>& attribute_names, const std::string& generator) {
    SurfaceWriter writer(path, attribute_names, generator);
    constexpr std::size_t kBlock = 1 << 14;
    std::vector<SurfacePoint> points;
    for (std::size_t first = 0; first < surface.points.size(); first += kBlock) {
        points.clear();
        for (std::size_t i = first; i < std::min(first + kBlock, surface.points.size()); ++i) {
            SurfacePoint& p = points.emplace_back();
            p.position = surface.points[i];
            p.level = surface.levels[i];
            for (std::uint32_t a = 0; a < surface.attribute_count; ++a)
                p.attributes[a] = surface.attributes[i * surface.attribute_count + a];
        }
        writer.add_points(points.data(), points.size());
    }
    std::vector<SurfaceTriangle> triangles;
    std::vector<std::array<Vec3, 3>> corners;
    for (std::size_t first = 0; first < surface.triangles.size(); first += kBlock) {
        triangles.clear();
        corners.clear();
        for (std::size_t t = first; t < std::min(first + kBlock, surface.triangles.size()); ++t) {
            const auto& tri = surface.triangles[t];
            triangles.push_back({tri[0], tri[1], tri[2]});
            corners.push_back({surface.points[tri[0]], surface.points[tri[1]], surface.points[tri[2]]});
        }
        writer.add_triangles(triangles.data(), corners.data(), triangles.size());
    }
    writer.finish();
}

SurfaceRefineResult refine_surface_job(const PreparedRefineJob& job, const SurfaceMesh& surface,
                                       const std::string& name) {
    const RefineJobOptions& o = job.options();
    const std::uint32_t attributes = job.header().attribute_count;
    if (const FieldCriterion* field = job.field_criterion())
        return refine_surface(surface, *field, o.limits, attributes, o.threads, name);
    return refine_surface(surface, *job.sphere_criterion(), o.limits, attributes, o.threads, name);
}

}  // namespace tetstream
