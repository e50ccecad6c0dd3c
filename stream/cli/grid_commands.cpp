// tetstream grid: make level sets with OpenVDB's own tools, and describe
// .vdb files, so a new user can start without a grid of their own.
#include "grid_commands.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Count.h>
#include <openvdb/tools/LevelSetPlatonic.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/MeshToVolume.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "tetstream/stream/detail/physical_memory.h"
#include "tetstream/core/printable.h"
#include "tetstream/criteria/grid_set.h"
#include "tetstream/criteria/vdb_file_check.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/surface_mesh.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream::cli {
namespace {

namespace fs = std::filesystem;

void write_grid(openvdb::FloatGrid::Ptr grid, const GridMakeOptions& o) {
    if (grid->activeVoxelCount() == 0)
        throw SettingError(o.output + ": the level set has no active voxel (is the shape finite and larger "
                                               "than a voxel?): not written");
    grid->setName(o.name);
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    // OpenVDB writes by path and does not report a short write (a full
    // disk leaves a truncated file it calls written): write the temporary,
    // read every grid back in full, and only then give it its name.
    AtomicOutputFile out(o.output);
    out.close_for_path_writer();
    try {
        openvdb::io::File file(out.temporary());
        openvdb::GridPtrVec grids{grid};
        file.write(grids);
        file.close();
        openvdb::io::File check(out.temporary());
        check.open(false);
        const openvdb::GridBase::Ptr back = check.readGrid(o.name);
        if (!back || back->activeVoxelCount() != grid->activeVoxelCount())
            throw IoError(o.output + ": the written grid does not read back whole (disk full?)");
        check.close();
    } catch (const openvdb::Exception& e) {
        throw IoError(o.output + ": writing the grid failed (disk full?): " + e.what());
    }
    out.commit();
    std::printf("%s: level set '%s', voxel %g, half-width %g voxels, %llu active voxels\n", o.output.c_str(),
                o.name.c_str(), o.voxel, o.half_width, static_cast<unsigned long long>(grid->activeVoxelCount()));
}

/// Refuses a level set whose narrow band would not fit in memory, or that
/// would hold no surface, before OpenVDB allocates it. The band is the
/// shape's surface thickened by w = half_width voxels on both sides; its
/// volume is at most area * 2w + 4 pi size w^2 + 4/3 pi w^3 (Steiner's formula
/// for a convex shape of diameter `size`; for a sphere it is the exact
/// shell), about 8 bytes a voxel in a float tree's leaves and masks.
void check_band(const GridMakeOptions& o, double area, double size, double band_volume, const std::string& what) {
    char text[400];
    if (!std::isfinite(area) || !std::isfinite(size) || !(size > 0.0))
        throw SettingError(what + ": the shape's size must be a positive finite number");
    if (!(o.voxel > 0.0) || !std::isfinite(o.voxel)) throw SettingError(what + ": --voxel must be positive");
    if (size < 2.0 * o.voxel) {
        std::snprintf(text, sizeof text,
                      "%s: the shape (size %g) is smaller than two voxels (--voxel %g): the grid would hold no "
                      "surface",
                      what.c_str(), size, o.voxel);
        throw SettingError(text);
    }
    const double voxels = band_volume / (o.voxel * o.voxel * o.voxel);
    const double bytes = 8.0 * voxels, limit = 0.5 * physical_memory_bytes();
    if (!(voxels < 4e9) || bytes > limit) {
        std::snprintf(text, sizeof text,
                      "%s: about %.3g voxels (%.3g GB) at --voxel %g and --half-width %g, more than half this "
                      "machine's %.3g GB of memory: use a larger voxel or a narrower band",
                      what.c_str(), voxels, bytes * 1e-9, o.voxel, o.half_width, physical_memory_bytes() * 1e-9);
        throw SettingError(text);
    }
}

double convex_band_volume(double area, double size, double w) {
    return area * 2.0 * w + 4.0 * M_PI * size * w * w + 4.0 / 3.0 * M_PI * w * w * w;
}

void print_grid(const openvdb::GridBase& g) {
    const openvdb::CoordBBox box = g.evalActiveVoxelBoundingBox();
    const openvdb::Vec3d lo = g.indexToWorld(box.min().asVec3d()), hi = g.indexToWorld(box.max().asVec3d());
    std::printf("  %-16s %-8s %-12s voxel %g, %llu active voxels, active box [%g %g %g] .. [%g %g %g]",
                printable(g.getName()).c_str(), g.valueType().c_str(),
                openvdb::GridBase::gridClassToString(g.getGridClass()).c_str(), g.voxelSize()[0],
                static_cast<unsigned long long>(g.activeVoxelCount()), lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
    if (const auto* f = dynamic_cast<const openvdb::FloatGrid*>(&g)) {
        const auto range = openvdb::tools::minMax(f->tree());
        std::printf(", values %g .. %g, background %g", range.min(), range.max(), f->background());
    }
    std::printf("\n");
}

}  // namespace

int run_grid_sphere(const GridMakeOptions& o, const std::array<double, 3>& center, double radius) {
    for (double c : center)
        if (!std::isfinite(c)) throw SettingError("grid sphere: --center must be finite");
    // The shell between radius - w and radius + w, expanded (no cancellation).
    const double w = o.half_width * o.voxel;
    const double shell = radius > w ? 4.0 / 3.0 * M_PI * (6.0 * radius * radius * w + 2.0 * w * w * w)
                                    : 4.0 / 3.0 * M_PI * std::pow(radius + w, 3);
    check_band(o, 4.0 * M_PI * radius * radius, 2.0 * radius, shell, "grid sphere");
    openvdb::initialize();
    write_grid(openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
                   static_cast<float>(radius), openvdb::Vec3f(float(center[0]), float(center[1]), float(center[2])),
                   static_cast<float>(o.voxel), static_cast<float>(o.half_width)),
               o);
    return 0;
}

int run_grid_box(const GridMakeOptions& o, const std::array<double, 3>& lo, const std::array<double, 3>& hi) {
    for (int a = 0; a < 3; ++a)
        if (!(hi[a] > lo[a]) || !std::isfinite(lo[a]) || !std::isfinite(hi[a]))
            throw SettingError("grid box: --max must exceed --min on every axis, both finite");
    const double dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    const double area = 2.0 * (dx * dy + dy * dz + dz * dx), diameter = std::sqrt(dx * dx + dy * dy + dz * dz);
    check_band(o, area, std::min({dx, dy, dz}), convex_band_volume(area, diameter, o.half_width * o.voxel),
               "grid box");
    openvdb::initialize();
    const auto transform = openvdb::math::Transform::createLinearTransform(o.voxel);
    write_grid(openvdb::tools::createLevelSetBox<openvdb::FloatGrid>(
                   openvdb::math::BBox<openvdb::Vec3s>(openvdb::Vec3s(float(lo[0]), float(lo[1]), float(lo[2])),
                                                       openvdb::Vec3s(float(hi[0]), float(hi[1]), float(hi[2]))),
                   *transform, static_cast<float>(o.half_width)),
               o);
    return 0;
}

int run_grid_platonic(const GridMakeOptions& o, int faces, double scale, const std::array<double, 3>& center) {
    if (faces != 4 && faces != 6 && faces != 8 && faces != 12 && faces != 20)
        throw SettingError("grid platonic: --faces must be 4, 6, 8, 12 or 20");
    for (double c : center)
        if (!std::isfinite(c)) throw SettingError("grid platonic: --center must be finite");
    // Within the sphere of radius `scale` about the centre: its area bounds the solid's.
    check_band(o, 4.0 * M_PI * scale * scale, scale,
               convex_band_volume(4.0 * M_PI * scale * scale, 2.0 * scale, o.half_width * o.voxel), "grid platonic");
    openvdb::initialize();
    write_grid(
        openvdb::tools::createLevelSetPlatonic<openvdb::FloatGrid>(
            faces, static_cast<float>(scale), openvdb::Vec3f(float(center[0]), float(center[1]), float(center[2])),
            static_cast<float>(o.voxel), static_cast<float>(o.half_width)),
        o);
    return 0;
}

int run_grid_from_mesh(const GridMakeOptions& options, const std::string& surface, bool allow_open) {
    const SurfaceMesh mesh = read_surface(surface);
    const SurfaceEdges edges = count_unpaired_edges(mesh);
    if ((edges.open > 0 || edges.non_manifold > 0) && !allow_open) {
        char text[300];
        std::snprintf(text, sizeof text,
                      "%s: the surface is not closed: %llu edges bound one triangle (the first between points %u and "
                      "%u), %llu bound three or more; a level set needs an inside (repair the mesh, or pass "
                      "--allow-open for OpenVDB's best guess)",
                      surface.c_str(), static_cast<unsigned long long>(edges.open), edges.first_open[0] + 1,
                      edges.first_open[1] + 1, static_cast<unsigned long long>(edges.non_manifold));
        throw FormatError(text);
    }
    std::vector<openvdb::Vec3s> points(mesh.points.size());
    std::vector<openvdb::Vec3I> triangles(mesh.triangles.size());
    openvdb::BBoxd box;
    for (std::size_t i = 0; i < points.size(); ++i) {
        points[i] = openvdb::Vec3s(mesh.points[i][0], mesh.points[i][1], mesh.points[i][2]);
        box.expand(openvdb::Vec3d(points[i]));
    }
    double area = 0;
    for (std::size_t t = 0; t < triangles.size(); ++t) {
        const auto& c = mesh.triangles[t];
        triangles[t] = openvdb::Vec3I(c[0], c[1], c[2]);
        const openvdb::Vec3d a(points[c[0]]), b(points[c[1]]), d(points[c[2]]);
        area += 0.5 * (b - a).cross(d - a).length();
    }
    const openvdb::Vec3d extent = box.extents();
    GridMakeOptions o = options;
    const double largest = std::max({extent[0], extent[1], extent[2]});
    if (!o.voxel_given && largest > 0 && std::isfinite(largest)) o.voxel = largest / 400;
    // The band about a surface of that area, with its rims (Steiner's formula over the bounding box's diagonal).
    check_band(o, area, std::min({extent[0], extent[1], extent[2]}),
               convex_band_volume(area, extent.length(), o.half_width * o.voxel), "grid from-mesh " + surface);
    openvdb::initialize();
    const auto transform = openvdb::math::Transform::createLinearTransform(o.voxel);
    std::vector<openvdb::Vec4I> quads;
    auto grid = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*transform, points, triangles, quads,
                                                                   static_cast<float>(o.half_width));
    std::printf("%s: %zu vertices, %zu triangles%s\n", surface.c_str(), points.size(), triangles.size(),
                edges.open + edges.non_manifold > 0 ? " (not closed: --allow-open)" : "");
    write_grid(grid, o);
    return 0;
}

int run_grid_info(const std::string& path) {
    openvdb::initialize();
    if (!fs::exists(path)) throw GridError(path + ": no such grid file");
    const std::vector<VdbGridEntry> entries = check_vdb_file(path);
    openvdb::io::File file(path);
    std::printf("%s:\n", path.c_str());
    try {
        file.open(/*delayLoad=*/false);
        for (const VdbGridEntry& e : entries) {
            if (!e.supported) {
                std::printf("  %-16s %-8s (not read: tetstream samples float, double, vec3s and vec3d grids)\n",
                            e.name.c_str(), e.value_type.c_str());
                continue;
            }
            print_grid(*file.readGrid(e.name));
        }
    } catch (const openvdb::Exception& e) {
        throw GridError(path + ": OpenVDB cannot read it (damaged?): " + e.what());
    }
    file.close();
    return 0;
}

}  // namespace tetstream::cli
