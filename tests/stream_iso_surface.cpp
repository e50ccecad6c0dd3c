// Tests of stream/iso_surface.h and `tetstream surface`: the level set of a
// sampled attribute over leaves in many chunks is closed and manifold (every
// edge in two triangles, Euler characteristic 2 for the sphere), faces
// outward, lies near the analytic sphere, is the same for any thread count
// and for a dataset of the same leaves; smoothing keeps the triangles and
// the rim; bad input is a clear error that writes nothing.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "stream_check.h"
#include "tetstream/core/geometry.h"
#include "tetstream/stream/iso_surface.h"
#include "tetstream/stream/surface_mesh.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

Vec3 point(const SurfaceMesh& m, std::uint32_t i) {
    return {m.points[i][0], m.points[i][1], m.points[i][2]};
}

double enclosed_volume(const SurfaceMesh& m) {
    double v = 0;
    for (const auto& t : m.triangles)
        v += orient3d(Vec3{0.5, 0.5, 0.5}, point(m, t[0]), point(m, t[1]), point(m, t[2])) / 6.0;
    return v;
}

/// The largest distance of a point from the default sphere (centre 0.5, radius 0.3).
double farthest_from_sphere(const SurfaceMesh& m) {
    double d = 0;
    for (std::uint32_t i = 0; i < m.points.size(); ++i)
        d = std::max(d, std::abs(norm(sub(point(m, i), Vec3{0.5, 0.5, 0.5})) - 0.3));
    return d;
}

/// The smallest angle of each triangle, in degrees, sorted.
std::vector<double> smallest_angles(const SurfaceMesh& m) {
    std::vector<double> out;
    for (const auto& t : m.triangles) {
        double least = 180;
        for (int k = 0; k < 3; ++k) {
            const Vec3 a = point(m, t[k]), b = point(m, t[(k + 1) % 3]), c = point(m, t[(k + 2) % 3]);
            const Vec3 u = sub(b, a), v = sub(c, a);
            least = std::min(least, std::acos(std::clamp(dot(u, v) / (norm(u) * norm(v)), -1.0, 1.0)) * 180 / M_PI);
        }
        out.push_back(least);
    }
    std::sort(out.begin(), out.end());
    return out;
}

IsoSurfaceReport extract(const std::string& in, const fs::path& out, unsigned threads, double iso = 0.0,
                         unsigned smooth = 0) {
    IsoSurfaceOptions o;
    o.input = in;
    o.output = out.string();
    o.threads = threads;
    o.iso = iso;
    o.smooth_iterations = smooth;
    return extract_iso_surface(o);
}

}  // namespace

TEST_CASE("iso_surface: the sphere cut from leaves in many chunks is closed, outward and near the sphere",
          "[stream][iso_surface]") {
    const auto dir = test::work_dir("iso_surface_sphere");
    const test::RefinedBox box = test::refined_box(dir, 0.01);
    const TetsReader leaves(box.leaves);
    REQUIRE(leaves.chunk_count() > 20);
    const IsoSurfaceReport one = extract(box.leaves, dir / "one.ply", 1);
    const IsoSurfaceReport two = extract(box.leaves, dir / "two.ply", 2);
    CHECK(test::file_bytes(dir / "one.ply") == test::file_bytes(dir / "two.ply"));
    CHECK(one.leaves == leaves.summary().tet_count);
    CHECK(one.attribute_name == "phi");
    CHECK(one.shared_points > 100);  // the seams between chunks were crossed
    CHECK(one.value_min < 0);
    CHECK(one.value_max > 0);
    const SurfaceMesh s = read_surface((dir / "one.ply").string());
    CHECK(s.points.size() == one.points);
    CHECK(s.triangles.size() == one.triangles);
    CHECK(s.triangles.size() > 10000);
    const SurfaceEdges edges = count_unpaired_edges(s);
    CHECK(edges.open == 0);
    CHECK(edges.non_manifold == 0);
    // A closed surface of genus 0: V - E + F = 2 with E = 3F/2.
    CHECK(2 * std::int64_t(s.points.size()) - std::int64_t(s.triangles.size()) == 4);
    // Facing outward (phi grows outward): the enclosed volume is positive, near the ball's.
    const double ball = 4.0 / 3.0 * M_PI * 0.3 * 0.3 * 0.3;
    CHECK(enclosed_volume(s) == Approx(ball).epsilon(0.01));
    // Linear interpolation of the distance over leaves of edge 0.01 to 0.02:
    // the cut is within a few 1e-4 of the sphere.
    CHECK(farthest_from_sphere(s) < 1e-3);
    // Every other format: the same counts, closed.
    for (const char* name : {"s.stl", "s.obj"}) {
        extract(box.leaves, dir / name, 2);
        const SurfaceMesh back = read_surface((dir / name).string());
        CHECK(back.triangles.size() == one.triangles);
        CHECK(count_unpaired_edges(back).open == 0);
    }
}

TEST_CASE("iso_surface: a dataset of the same leaves, cut in shards, gives the same surface",
          "[stream][iso_surface][dataset]") {
    const auto dir = test::work_dir("iso_surface_dataset");
    const test::RefinedBox box = test::refined_box(dir, 0.02);
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    for (const char* shard : {"1/3", "0/3", "2/3"})
        REQUIRE(test::run(cli + " refine box.tets -o ds --min-length 0.02 --quiet --shard " + shard).status == 0);
    REQUIRE(test::content_digest((dir / "ds").string()) == test::content_digest(box.leaves));
    extract(box.leaves, dir / "file.vtp", 2);
    extract((dir / "ds").string(), dir / "dataset.vtp", 2);
    CHECK(test::file_bytes(dir / "file.vtp") == test::file_bytes(dir / "dataset.vtp"));
}

TEST_CASE("iso_surface: a level set that leaves the box has a rim on the box, which smoothing keeps",
          "[stream][iso_surface]") {
    const auto dir = test::work_dir("iso_surface_rim");
    const test::RefinedBox box = test::refined_box(dir, 0.02);
    // phi = 0.25: a sphere of radius 0.55 about the box's centre, cut by its faces.
    extract(box.leaves, dir / "cut.obj", 2, 0.25);
    const IsoSurfaceReport smooth = extract(box.leaves, dir / "smooth.obj", 2, 0.25, 10);
    const SurfaceMesh cut = read_surface((dir / "cut.obj").string());
    const SurfaceMesh smoothed = read_surface((dir / "smooth.obj").string());
    const SurfaceEdges edges = count_unpaired_edges(cut);
    CHECK(edges.open > 0);
    CHECK(edges.non_manifold == 0);
    REQUIRE(smooth.edges_counted);
    CHECK(smooth.open_edges == edges.open);
    CHECK(smooth.non_manifold_edges == 0);
    CHECK(smoothed.triangles == cut.triangles);
    REQUIRE(smoothed.points.size() == cut.points.size());
    // The rim lies on the box's faces, and stays there, bit for bit.
    std::vector<std::uint8_t> on_box(cut.points.size(), 0);
    for (std::uint32_t i = 0; i < cut.points.size(); ++i)
        for (const float x : cut.points[i])
            on_box[i] |= x == 0.0f || x == 1.0f;
    std::size_t rim = 0, moved = 0;
    for (std::uint32_t i = 0; i < cut.points.size(); ++i) {
        rim += on_box[i];
        if (on_box[i]) CHECK(smoothed.points[i] == cut.points[i]);
        moved += smoothed.points[i] != cut.points[i];
    }
    CHECK(rim >= edges.open);
    CHECK(moved > cut.points.size() / 2);
    // Smoothing the triangles, not the tetrahedra, mends the thin ones the cut makes.
    const std::vector<double> before = smallest_angles(cut), after = smallest_angles(smoothed);
    CHECK(after[after.size() / 100] > before[before.size() / 100]);
    CHECK(after[after.size() / 2] > before[before.size() / 2]);
}

TEST_CASE("iso_surface: a file without the attribute, a bad level or format, a damaged value: named, nothing written",
          "[stream][iso_surface]") {
    const auto dir = test::work_dir("iso_surface_errors");
    const test::RefinedBox box = test::refined_box(dir, 0.05);
    const auto out = dir / "out.ply";
    const auto fails = [&](IsoSurfaceOptions o, const std::string& message) {
        if (o.output.empty()) o.output = out.string();
        try {
            extract_iso_surface(o);
            FAIL("no error");
        } catch (const Error& e) {
            CHECK_THAT(e.what(), Catch::Contains(message));
        }
        CHECK_FALSE(fs::exists(out));
    };
    IsoSurfaceOptions o;
    o.input = box.box;  // the input mesh: no attribute
    fails(o, "carry no vertex attribute");
    o.input = box.leaves;
    o.attribute = "density";
    fails(o, "no vertex attribute named 'density' (it has 'phi')");
    o.attribute.clear();
    o.iso = std::numeric_limits<double>::quiet_NaN();
    fails(o, "finite");
    o.iso = 0;
    o.output = (dir / "out.vtu").string();
    fails(o, "a surface is written as .stl, .obj, .ply or .vtp");
    CHECK_FALSE(fs::exists(dir / "out.vtu"));
    o.output.clear();
    // A value no sampler writes: the chunk and the vertex named.
    const std::string nan_leaves = (dir / "nan.tets").string();
    test::rewrite_chunks(box.leaves, nan_leaves, [](std::uint64_t k, ChunkData& c) {
        if (k == 3) c.vertices[5].attributes[0] = std::numeric_limits<double>::infinity();
    });
    o.input = nan_leaves;
    fails(o, "chunk 3, vertex 5: attribute 0 is inf");
    // A truncated file.
    fs::copy_file(box.leaves, dir / "cut.tets");
    fs::resize_file(dir / "cut.tets", fs::file_size(dir / "cut.tets") / 2);
    o.input = (dir / "cut.tets").string();
    fails(o, "cut.tets");
    for (const auto& e : fs::directory_iterator(dir))
        CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
}

TEST_CASE("cli: surface cuts the leaves as the guide shows, VTK reads it, misuse is a usage error",
          "[stream][cli][iso_surface]") {
    const auto dir = test::work_dir("cli_surface");
    test::refined_box(dir, 0.02);
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    const test::Run r = test::run(cli + " surface leaves.tets -o sphere.vtp --report surface.json");
    INFO(r.output);
    REQUIRE(r.status == 0);
    CHECK_THAT(r.output, Catch::Contains("sphere.vtp: ") && Catch::Contains("of 'phi' cut from"));
    std::ifstream report(dir / "surface.json");
    const std::string json((std::istreambuf_iterator<char>(report)), std::istreambuf_iterator<char>());
    CHECK_THAT(json, Catch::Contains("\"triangles\"") && Catch::Contains("\"cut_leaves\""));
    const test::Run vtk = test::run(
        "/usr/bin/python3 -c \"import vtk; r = vtk.vtkXMLPolyDataReader(); r.SetFileName('" +
        (dir / "sphere.vtp").string() +
        "'); r.Update(); g = r.GetOutput(); f = vtk.vtkFeatureEdges(); f.SetInputData(g); f.BoundaryEdgesOn(); "
        "f.NonManifoldEdgesOn(); f.FeatureEdgesOff(); f.ManifoldEdgesOff(); f.Update(); "
        "print(g.GetNumberOfPolys(), f.GetOutput().GetNumberOfCells(), "
        "max(abs(x) for x in g.GetPointData().GetArray('phi').GetRange()))\"");
    INFO(vtk.output);
    REQUIRE(vtk.status == 0);
    const std::size_t polys = std::stoull(vtk.output);
    CHECK(polys > 1000);
    CHECK_THAT(vtk.output, Catch::Contains(" 0 0.0"));  // no open or non-manifold edge; phi is the level
    CHECK_THAT(json, Catch::Contains("\"triangles\": " + std::to_string(polys)));
    for (const auto& [args, message] : {std::pair<std::string, std::string>{" leaves.tets -o s.vtu", "surface writes"},
                                        {" leaves.tets -o s.ply --iso nan", "--iso"},
                                        {" leaves.tets -o s.ply --attribute rho", "'rho'"},
                                        {" box.tets -o s.ply", "carry no vertex attribute"},
                                        {" missing.tets -o s.ply", "missing.tets"}}) {
        const test::Run bad = test::run(cli + " surface" + args);
        INFO(args << ": " << bad.output);
        CHECK(bad.status != 0);
        CHECK_THAT(bad.output, Catch::Contains(message));
    }
    CHECK_FALSE(fs::exists(dir / "s.ply"));
    CHECK_FALSE(fs::exists(dir / "s.vtu"));
}
