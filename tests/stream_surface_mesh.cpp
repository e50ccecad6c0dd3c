// Tests of stream/surface_mesh.h, the surfaces `grid from-mesh` reads:
// each format reads the same closed surface; counts, indices and numbers
// are checked in full; an open surface is refused by the command.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "stream_check.h"
#include "tetstream/stream/surface_mesh.h"
#include "tetstream/stream/tets_file.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

const char* const kTetObj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2/7 3/7 4/7\n";

std::string tet_stl() {
    const char* facets[] = {"0 0 0|0 1 0|1 0 0", "0 0 0|1 0 0|0 0 1", "0 0 0|0 0 1|0 1 0", "1 0 0|0 1 0|0 0 1"};
    std::string s = "solid t\n";
    for (const char* f : facets) {
        std::string corners = f;
        s += "facet normal 0 0 0\nouter loop\n";
        for (std::size_t at = 0, bar; at != std::string::npos; at = bar == std::string::npos ? bar : bar + 1) {
            bar = corners.find('|', at);
            s += "vertex " + corners.substr(at, bar == std::string::npos ? bar : bar - at) + "\n";
        }
        s += "endloop\nendfacet\n";
    }
    return s + "endsolid t\n";
}

std::string tet_ply(const std::string& extra_header = "", const std::string& faces = "") {
    return "ply\nformat ascii 1.0\ncomment made by a test\nelement vertex 4\nproperty float x\nproperty float y\n"
           "property float z\nproperty uchar red\nelement face 4\nproperty list uchar int vertex_indices\n" +
           extra_header + "end_header\n0 0 0 9\n1 0 0 9\n0 1 0 9\n0 0 1 9\n" +
           (faces.empty() ? "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n" : faces);
}

}  // namespace

TEST_CASE("surface_mesh: STL, OBJ and PLY read one closed tetrahedron", "[stream][surface]") {
    const auto dir = test::work_dir("surface_formats");
    for (const std::string& path :
         {test::write_file(dir / "t.stl", tet_stl()), test::write_file(dir / "t.obj", kTetObj),
          test::write_file(dir / "t.PLY", tet_ply())}) {
        INFO(path);
        const SurfaceMesh s = read_surface(path);
        CHECK(s.points.size() == 4);  // STL's twelve corners welded to four
        CHECK(s.triangles.size() == 4);
        const SurfaceEdges e = count_unpaired_edges(s);
        CHECK(e.open == 0);
        CHECK(e.non_manifold == 0);
    }
    SurfaceMesh open =
        read_surface(test::write_file(dir / "open.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\n"));
    CHECK(count_unpaired_edges(open).open == 4);
}

TEST_CASE("surface_mesh: bad numbers, counts and indices name the file and the place", "[stream][surface]") {
    const auto dir = test::work_dir("surface_bad");
    const struct {
        std::string name, bytes, message;
    } cases[] = {
        {"a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 abc\n", "line 4: 'abc' is not a vertex"},
        {"b.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 1.5\n", "'1.5' is not a vertex"},
        {"c.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "'4' is not a vertex of the 3 before it"},
        {"d.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n", "is not a vertex"},
        {"e.obj", "v 0 0x\n", "line 1: expected 'v x y z'"},
        {"f.obj", "v 0 0 1e39\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", "not a finite float"},
        {"g.obj", "v 0 0 0\nf 1 1\n", "a face needs three vertices"},
        {"a.stl", "solid x\nvertex 0 0 0\nvertex 1 0\n", "line 3: expected 'vertex x y z'"},
        {"b.stl", "solid x\nvertex 0 0 0\nvertex 1 0 0\n", "not three to a facet"},
        {"c.stl", "", "no triangles"},
        {"a.ply", tet_ply("", "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 7\n"), "vertex index 7"},
        {"b.ply", tet_ply("", "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2\n"), "the body ends early"},
        {"c.ply", tet_ply("", "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 2.5\n"), "'2.5' is not a whole number"},
        {"d.ply", tet_ply("", "3 0 2 1\n3 0 1 3\n3 0 3 2\n1e30 1 2 3\n"), "a face of"},
        {"e.ply", "ply\nformat ascii 1.0\nelement vertex 99999999999999\nproperty float x\nend_header\n",
         "element count '99999999999999' is not a whole number the file can hold"},
        {"f.ply", "ply\nformat binary_big_endian 1.0\nend_header\n", "binary_big_endian' is not supported"},
        {"g.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty quaternion q\nend_header\n", "unknown property"},
        {"h.ply", "ply\nformat ascii 1.0\n", "no end_header"},
        {"i.ply", "PLY\n", "not a PLY file"},
        {"x.off", "OFF\n", "unknown surface format '.off'"},
    };
    for (const auto& c : cases) {
        const std::string path = test::write_file(dir / c.name, c.bytes);
        INFO(c.name);
        CHECK_THROWS_AS(read_surface(path), FormatError);
        CHECK_THROWS_WITH(read_surface(path), Catch::StartsWith(path) && Catch::Contains(c.message));
    }
}

TEST_CASE("surface_mesh: grid from-mesh refuses an open surface unless told, and writes nothing", "[stream][surface]") {
    const auto dir = test::work_dir("surface_cli");
    const std::string open =
        test::write_file(dir / "open.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\n");
    const std::string closed = test::write_file(dir / "t.obj", kTetObj);
    const std::string out = (dir / "g.vdb").string();
    test::Run r = test::run(test::cli() + " grid from-mesh " + open + " --voxel 0.05 -o " + out);
    CHECK(r.status != 0);
    CHECK_THAT(r.output, Catch::Contains(open + ": the surface is not closed: 3 edges bound one triangle"));
    CHECK_FALSE(fs::exists(out));
    r = test::run(test::cli() + " grid from-mesh " + open + " --voxel 0.05 --allow-open -o " + out);
    CHECK(r.status == 0);
    CHECK_THAT(r.output, Catch::Contains("not closed"));
    r = test::run(test::cli() + " grid from-mesh " + closed + " --voxel 0.05 -o " + out);
    INFO(r.output);
    CHECK(r.status == 0);
    CHECK_THAT(r.output, Catch::Contains("4 vertices, 4 triangles") && Catch::Contains("active voxels"));
    r = test::run(test::cli() + " grid from-mesh " + closed + " --voxel 1e-6 -o " + out);
    CHECK(r.status != 0);
    CHECK_THAT(r.output, Catch::Contains("more than half this machine's"));
}
