// tetstream-bench-surface: the surfaces `tetstream surface` cut from leaves
// beside OpenVDB's own tools::volumeToMesh on the grid the leaves sampled.
//
//   tetstream-bench-surface GRID.vdb[:NAME] [--center X Y Z] [--radius R] [--repeat N] SURFACE...
//
// Runs volumeToMesh on the grid (iso-value 0, adaptivity 0: its finest
// mesh, quadrilaterals counted as two triangles) N times, the best time
// kept, and measures its mesh and each SURFACE file (.stl, .obj, .ply, read
// by surface_mesh.h) alike: triangles and points; edges in one triangle or
// in three or more (both 0: closed and manifold); the distance of the
// points to the analytic sphere |p - centre| - radius, mean and largest;
// each triangle's smallest angle, the least and the 1st percentile. Prints
// a Markdown table; asserts nothing.
#include <openvdb/tools/VolumeToMesh.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "tetstream/core/geometry.h"
#include "tetstream/criteria/grid_set.h"
#include "tetstream/stream/surface_mesh.h"

using namespace tetstream;

namespace {

struct Sphere {
    Vec3 center{0.5, 0.5, 0.5};
    double radius = 0.3;
};

struct Figures {
    std::size_t triangles = 0, points = 0;
    std::uint64_t open = 0, non_manifold = 0;
    double mean_distance = 0, max_distance = 0;
    double least_angle = 180, angle_p1 = 180;
};

Vec3 at(const SurfaceMesh& m, std::uint32_t i) {
    return {m.points[i][0], m.points[i][1], m.points[i][2]};
}

double smallest_angle(const SurfaceMesh& m, const std::array<std::uint32_t, 3>& t) {
    double least = 180;
    for (int k = 0; k < 3; ++k) {
        const Vec3 a = at(m, t[k]), u = sub(at(m, t[(k + 1) % 3]), a), v = sub(at(m, t[(k + 2) % 3]), a);
        const double c = dot(u, v) / (norm(u) * norm(v));
        least = std::min(least, std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI);
    }
    return least;
}

Figures measure(const SurfaceMesh& m, const Sphere& s) {
    Figures f;
    f.triangles = m.triangles.size();
    f.points = m.points.size();
    const SurfaceEdges e = count_unpaired_edges(m);
    f.open = e.open;
    f.non_manifold = e.non_manifold;
    for (std::uint32_t i = 0; i < m.points.size(); ++i) {
        const double d = std::abs(norm(sub(at(m, i), s.center)) - s.radius);
        f.mean_distance += d;
        f.max_distance = std::max(f.max_distance, d);
    }
    f.mean_distance /= double(std::max<std::size_t>(1, m.points.size()));
    std::vector<double> angles;
    angles.reserve(m.triangles.size());
    for (const auto& t : m.triangles)
        angles.push_back(smallest_angle(m, t));
    std::sort(angles.begin(), angles.end());
    if (!angles.empty()) {
        f.least_angle = angles.front();
        f.angle_p1 = angles[angles.size() / 100];
    }
    return f;
}

/// volumeToMesh's finest mesh, its quadrilaterals split along a diagonal.
SurfaceMesh vdb_mesh(const openvdb::DoubleGrid& grid, double& seconds, int repeat) {
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> triangles;
    std::vector<openvdb::Vec4I> quads;
    seconds = 1e300;
    for (int r = 0; r < repeat; ++r) {
        points.clear();
        triangles.clear();
        quads.clear();
        const auto start = std::chrono::steady_clock::now();
        openvdb::tools::volumeToMesh(grid, points, triangles, quads, 0.0, 0.0);
        seconds = std::min(seconds, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    SurfaceMesh m;
    for (const auto& p : points)
        m.points.push_back({p[0], p[1], p[2]});
    for (const auto& t : triangles)
        m.triangles.push_back({t[0], t[1], t[2]});
    for (const auto& q : quads) {
        m.triangles.push_back({q[0], q[1], q[2]});
        m.triangles.push_back({q[0], q[2], q[3]});
    }
    return m;
}

void row(const std::string& name, const Figures& f, const std::string& seconds) {
    std::printf("| %s | %zu | %zu | %llu / %llu | %.3g | %.3g | %.2f | %.2f | %s |\n", name.c_str(), f.triangles,
                f.points, static_cast<unsigned long long>(f.open), static_cast<unsigned long long>(f.non_manifold),
                f.mean_distance, f.max_distance, f.least_angle, f.angle_p1, seconds.c_str());
}

[[noreturn]] void usage() {
    std::fprintf(stderr,
                 "usage: tetstream-bench-surface GRID.vdb[:NAME] [--center X Y Z] [--radius R] [--repeat N] "
                 "SURFACE...\n");
    std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) usage();
    Sphere sphere;
    int repeat = 3;
    std::vector<std::string> surfaces;
    for (int i = 2; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--center" && i + 3 < argc) {
            for (int k = 0; k < 3; ++k)
                sphere.center[k] = std::atof(argv[++i]);
        } else if (a == "--radius" && i + 1 < argc) {
            sphere.radius = std::atof(argv[++i]);
        } else if (a == "--repeat" && i + 1 < argc) {
            repeat = std::max(1, std::atoi(argv[++i]));
        } else if (a.rfind("--", 0) == 0) {
            usage();
        } else {
            surfaces.push_back(a);
        }
    }
    try {
        GridSet grids;
        grids.load(argv[1]);
        const Field& field = grids.fields().at(grids.find("", FieldKind::scalar, "volumeToMesh"));
        double seconds = 0;
        const SurfaceMesh vdb = vdb_mesh(*field.scalar, seconds, repeat);
        std::printf("surfaces beside volumeToMesh on %s (voxel %g); sphere centre (%g %g %g), radius %g\n\n",
                    field.label().c_str(), field.voxel, sphere.center[0], sphere.center[1], sphere.center[2],
                    sphere.radius);
        std::printf(
            "| surface | triangles | points | open / non-manifold edges | mean distance | max distance | "
            "least angle | 1st pct. angle | seconds |\n|---|---|---|---|---|---|---|---|---|\n");
        char text[32];
        std::snprintf(text, sizeof text, "%.3f (best of %d)", seconds, repeat);
        row("volumeToMesh", measure(vdb, sphere), text);
        for (const std::string& path : surfaces)
            row(path.substr(path.find_last_of('/') + 1), measure(read_surface(path), sphere), "see the command");
    } catch (const std::exception& e) {
        std::fprintf(stderr, "tetstream-bench-surface: %s\n", e.what());
        return 1;
    }
    return 0;
}
