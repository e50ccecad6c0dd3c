// Tests of stream/surface_refine.h and `tetstream refine-surface`: a closed
// surface refined by the triangle rule stays closed (every edge in exactly
// two triangles), keeps its area and orientation, is the same for any
// thread count, and reads back from every format it is written in.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "stream_check.h"
#include "tetstream/core/geometry.h"
#include "tetstream/criteria/analytic_sphere.h"
#include "tetstream/stream/surface_refine.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

/// The unit cube's surface, two triangles a face, oriented outward.
SurfaceMesh cube() {
    SurfaceMesh m;
    for (int i = 0; i < 8; ++i)
        m.points.push_back({float(i & 1), float(i >> 1 & 1), float(i >> 2 & 1)});
    const std::uint32_t quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                       {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        m.triangles.push_back({q[0], q[1], q[2]});
        m.triangles.push_back({q[0], q[2], q[3]});
    }
    return m;
}

SurfaceMesh as_surface(const RefinedSurface& r) {
    SurfaceMesh m;
    for (const Vec3& p : r.points)
        m.points.push_back({float(p[0]), float(p[1]), float(p[2])});
    m.triangles = r.triangles;
    return m;
}

double area(const RefinedSurface& r) {
    double a = 0;
    for (const auto& t : r.triangles)
        a += triangle_area(r.points[t[0]], r.points[t[1]], r.points[t[2]]);
    return a;
}

/// Σ over triangles of the signed volume of the cone from the origin: the
/// enclosed volume of a closed, consistently oriented surface.
double enclosed_volume(const RefinedSurface& r) {
    double v = 0;
    for (const auto& t : r.triangles)
        v += orient3d(Vec3{0, 0, 0}, r.points[t[0]], r.points[t[1]], r.points[t[2]]) / 6.0;
    return v;
}

void write_obj(const fs::path& path, const SurfaceMesh& m) {
    std::ofstream out(path);
    for (const auto& p : m.points)
        out << "v " << p[0] << ' ' << p[1] << ' ' << p[2] << '\n';
    for (const auto& t : m.triangles)
        out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
}

}  // namespace

TEST_CASE("surface_refine: a closed surface stays closed, with its area and volume, on any thread count",
          "[stream][surface_refine]") {
    const SurfaceMesh in = cube();
    REQUIRE(count_unpaired_edges(in).open == 0);
    const AnalyticSphereCriterion sphere({0.5, 0.5, 0.5}, 0.6);  // cuts every face of the cube
    RefineLimits limits;
    limits.min_length = 0.01;
    const SurfaceRefineResult one = refine_surface(in, sphere, limits, 1, 1, "cube");
    const SurfaceRefineResult two = refine_surface(in, sphere, limits, 1, 2, "cube");
    const RefinedSurface& s = one.surface;
    CHECK(s.triangles.size() > 1000 * in.triangles.size());
    const SurfaceEdges edges = count_unpaired_edges(as_surface(s));
    CHECK(edges.open == 0);
    CHECK(edges.non_manifold == 0);
    CHECK(area(s) == Approx(6.0).epsilon(1e-12));
    CHECK(enclosed_volume(s) == Approx(1.0).epsilon(1e-12));  // oriented as the input: outward
    CHECK(s.points.size() == s.triangles.size() / 2 + 2);     // Euler: a sphere's V - E + F = 2
    CHECK(two.surface.points == s.points);
    CHECK(two.surface.triangles == s.triangles);
    CHECK(two.threads == std::min(2u, pipeline_threads(0)));
    // The criterion's samples reach the points: phi of the analytic sphere.
    REQUIRE(s.attributes.size() == s.points.size());
    for (std::size_t i = 0; i < s.points.size(); i += 97)
        REQUIRE(s.attributes[i] == sphere.phi(s.points[i]));
    std::uint32_t deepest = 0;
    for (const std::uint32_t l : s.levels)
        deepest = std::max(deepest, l);
    CHECK(deepest >= 5);
}

TEST_CASE("surface_refine: every format reads back closed, and bad surfaces are clear errors",
          "[stream][surface_refine]") {
    const auto dir = test::work_dir("surface_refine_formats");
    const AnalyticSphereCriterion sphere({0.5, 0.5, 0.5}, 0.6);
    RefineLimits limits;
    limits.min_length = 0.05;
    const RefinedSurface s = refine_surface(cube(), sphere, limits, 1, 0, "cube").surface;
    REQUIRE(s.triangles.size() > 200);
    for (const std::string ext : {".stl", ".obj", ".ply"}) {
        INFO(ext);
        const std::string path = (dir / ("s" + ext)).string();
        write_surface(path, s, {"phi"}, "test");
        const SurfaceMesh back = read_surface(path);
        CHECK(back.triangles.size() == s.triangles.size());
        CHECK(back.points.size() == s.points.size());
        CHECK(count_unpaired_edges(back).open == 0);
    }
    const std::string vtp = (dir / "s.vtp").string();
    write_surface(vtp, s, {"phi"}, "test");
    // VTK's own reader (what ParaView uses): counts, arrays, values.
    const test::Run vtk = test::run(
        "/usr/bin/python3 -c \"import vtk; r = vtk.vtkXMLPolyDataReader(); r.SetFileName('" + vtp +
        "'); r.Update(); g = r.GetOutput(); d = g.GetPointData(); print(g.GetNumberOfPoints(), g.GetNumberOfPolys(), "
        "d.GetArray('level').GetRange()[1], repr(d.GetArray('phi').GetRange()[1]))\"");
    INFO(vtk.output);
    REQUIRE(vtk.status == 0);
    double phi_max = -1e300;
    std::uint32_t level_max = 0;
    for (std::size_t i = 0; i < s.points.size(); ++i) {
        phi_max = std::max(phi_max, s.attributes[i]);
        level_max = std::max(level_max, s.levels[i]);
    }
    const std::string counts = std::to_string(s.points.size()) + " " + std::to_string(s.triangles.size()) + " " +
                               std::to_string(level_max) + ".0 ";
    REQUIRE_THAT(vtk.output, Catch::StartsWith(counts));
    CHECK(std::stod(vtk.output.substr(counts.size())) == phi_max);
    CHECK_THROWS_AS(write_surface((dir / "s.vtk").string(), s, {"phi"}, "test"), SettingError);
    CHECK_FALSE(fs::exists(dir / "s.vtk"));

    SurfaceMesh flat = cube();
    flat.points.push_back({2, 0, 0});
    flat.triangles.push_back({0, 1, 8});  // collinear corners: zero area
    CHECK_THROWS_WITH(refine_surface(flat, sphere, limits, 1, 0, "flat.obj"),
                      Catch::Contains("flat.obj") && Catch::Contains("triangle 12") && Catch::Contains("zero area"));
}

TEST_CASE("cli: refine-surface refines a closed surface to a closed one, as the guide shows",
          "[stream][cli][surface_refine]") {
    const auto dir = test::work_dir("cli_refine_surface");
    write_obj(dir / "cube.obj", cube());
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    const test::Run r = test::run(cli +
                                  " refine-surface cube.obj -o fine.ply --sphere-radius 0.6 --min-length 0.02 "
                                  "--report fine.json");
    INFO(r.output);
    REQUIRE(r.status == 0);
    CHECK_THAT(r.output, Catch::Contains("fine.ply: ") && Catch::Contains("criterion calls"));
    const SurfaceMesh fine = read_surface((dir / "fine.ply").string());
    CHECK(fine.triangles.size() > 100 * 12);
    CHECK(count_unpaired_edges(fine).open == 0);
    CHECK(count_unpaired_edges(fine).non_manifold == 0);
    CHECK(fs::exists(dir / "fine.json"));
    // A grid criterion, the surface's own level set.
    REQUIRE(test::run(cli + " grid sphere --voxel 0.01 -o s.vdb").status == 0);
    const test::Run g = test::run(cli +
                                  " refine-surface cube.obj -o g.stl --grid s.vdb --split crossing "
                                  "--min-length 0.02 --quiet");
    INFO(g.output);
    REQUIRE(g.status == 0);
    CHECK(count_unpaired_edges(read_surface((dir / "g.stl").string())).open == 0);
    // What a user may get wrong: each a clear error, no output.
    for (const auto& [args, message] : {std::pair<std::string, std::string>{" cube.obj -o cube.obj", "cube.obj"},
                                        {" cube.obj -o out.vtu", "refine-surface writes .stl, .obj, .ply or .vtp"},
                                        {" missing.obj -o out.stl", "missing.obj"},
                                        {" cube.obj -o out.stl --min-length -1", "--min-length"},
                                        {" cube.obj -o out.stl --split surface", "grid"}}) {
        const test::Run bad = test::run(cli + " refine-surface" + args);
        INFO(args << ": " << bad.output);
        CHECK(bad.status != 0);
        CHECK_THAT(bad.output, Catch::Contains(message));
    }
    CHECK_FALSE(fs::exists(dir / "out.stl"));
    CHECK_FALSE(fs::exists(dir / "out.vtu"));
    const SurfaceMesh again = read_surface((dir / "cube.obj").string());
    CHECK(again.triangles.size() == 12);
}
