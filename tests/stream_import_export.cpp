// Tests of stream/mesh_jobs.h's import and export, against meshes and
// readers no one here wrote: gmsh's tutorial geometries meshed by gmsh, read
// back by gmsh and by meshio (/usr/bin/python3).
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "stream_check.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/refine_job.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

/// A mesh as the sorted list of its tetrahedra, each as its sorted corner
/// positions: equal for the same mesh whatever the numbering and order.
/// Sorting uses positions rounded to 2^-20 of the box, so that the last-digit
/// differences between ASCII and binary files do not reorder the list.
using Canonical = std::vector<std::array<Vec3, 4>>;
Canonical canonical_mesh(const std::string& tets_path) {
    Canonical out;
    TetsReader r(tets_path);
    const TetsSummary& s = r.summary();
    const double scale =
        std::max({s.bbox_max[0] - s.bbox_min[0], s.bbox_max[1] - s.bbox_min[1], s.bbox_max[2] - s.bbox_min[2]});
    auto rounded = [&](const Vec3& p) {
        return std::array<long long, 3>{std::llround(p[0] / scale * 0x1p20), std::llround(p[1] / scale * 0x1p20),
                                        std::llround(p[2] / scale * 0x1p20)};
    };
    auto less = [&](const Vec3& a, const Vec3& b) { return rounded(a) < rounded(b); };
    ChunkData c;
    for (std::uint64_t k = 0; k < r.chunk_count(); ++k) {
        r.read_chunk(k, c);
        for (const TetRecord& t : c.tets) {
            std::array<Vec3, 4> p{c.vertices[t.v[0]].position, c.vertices[t.v[1]].position, c.vertices[t.v[2]].position,
                                  c.vertices[t.v[3]].position};
            std::sort(p.begin(), p.end(), less);
            out.push_back(p);
        }
    }
    std::sort(out.begin(), out.end(), [&](const std::array<Vec3, 4>& a, const std::array<Vec3, 4>& b) {
        return std::lexicographical_compare(a.begin(), a.end(), b.begin(), b.end(), less);
    });
    return out;
}

/// Same tetrahedra, positions equal to 1e-12 of the box (text formats
/// print 16 or 17 significant digits).
bool same_mesh(const Canonical& a, const Canonical& b, double tolerance = 1e-12) {
    if (a.size() != b.size()) return false;
    for (std::size_t t = 0; t < a.size(); ++t)
        for (int k = 0; k < 4; ++k)
            for (int i = 0; i < 3; ++i)
                if (!(std::fabs(a[t][k][i] - b[t][k][i]) <= tolerance)) return false;
    return true;
}

ImportReport import_file(const std::string& in, const std::string& out, std::uint64_t chunk_tets = 2000) {
    ImportOptions o;
    o.input = in;
    o.output = out;
    o.chunk_tets = chunk_tets;
    return import_mesh(o);
}

void export_file(const std::string& in, const std::string& out) {
    ExportOptions o;
    o.input = in;
    o.output = out;
    o.chunks_per_piece = 3;
    export_mesh(o);
}

/// meshio's counts: "points tetrahedra".
std::string meshio_counts(const std::string& path) {
    const auto r = test::run("/usr/bin/python3 -c \"import meshio; m = meshio.read('" + path +
                             "'); print(len(m.points), sum(len(c.data) for c in m.cells if c.type == 'tetra'))\"");
    INFO(r.output);
    REQUIRE(r.status == 0);
    // The last line: meshio may print warnings first.
    std::string out = r.output;
    while (!out.empty() && out.back() == '\n')
        out.pop_back();
    return out.substr(out.rfind('\n') + 1);
}

}  // namespace

TEST_CASE("import: every Gmsh and MEDIT flavour of one mesh gives the same mesh", "[stream][import]") {
    const auto dir = test::work_dir("import_flavours");
    const std::string msh41 = test::gmsh_tutorial(dir, "t5", "-format msh41");
    const ImportReport r = import_file(msh41, (dir / "t5.tets").string());
    CHECK(r.tetrahedra > 5000);
    const auto reference = canonical_mesh((dir / "t5.tets").string());
    REQUIRE(reference.size() == r.tetrahedra);
    for (const std::string options : {"-format msh41 -bin", "-format msh22", "-format msh22 -bin", "-format mesh"}) {
        INFO(options);
        const std::string ext =
            options.find("mesh") != std::string::npos && options.find("msh") == std::string::npos ? ".mesh" : ".msh";
        const std::string name = "t5_" + std::to_string(std::hash<std::string>{}(options) % 100000);
        const std::string file = (dir / (name + ext)).string();
        const auto g = test::run("cd " + dir.string() + " && gmsh -3 -v 1 t5.geo -o " + file + " " + options);
        INFO(g.output);
        REQUIRE(g.status == 0);
        const std::string tets = (dir / (name + ".tets")).string();
        import_file(file, tets, 777);
        CHECK(same_mesh(canonical_mesh(tets), reference));
    }
    // A .vtu written by meshio (ASCII: tetstream reads ASCII and raw appended data).
    const std::string vtu = (dir / "t5_meshio.vtu").string();
    const auto m =
        test::run("/usr/bin/python3 -c \"import meshio; m = meshio.read('" + msh41 + "'); meshio.write('" + vtu +
                  "', meshio.Mesh(m.points, [c for c in m.cells if c.type == "
                  "'tetra']), binary=False)\"");
    INFO(m.output);
    REQUIRE(m.status == 0);
    import_file(vtu, (dir / "t5_meshio.tets").string());
    CHECK(same_mesh(canonical_mesh((dir / "t5_meshio.tets").string()), reference));
    // The chunks follow a space-filling curve: neighbouring chunks share few vertices.
    TetsReader t((dir / "t5.tets").string());
    CHECK(double(t.summary().vertex_records) < 1.5 * double(r.vertices));
}

TEST_CASE("export: gmsh and meshio read what export writes, and import reads it back", "[stream][export]") {
    const auto dir = test::work_dir("export_round_trip");
    const std::string msh = test::gmsh_tutorial(dir, "t5", "-format msh41");
    const std::string mesh = (dir / "t5.tets").string();
    import_file(msh, mesh);
    // Refine toward a sphere in the middle of the part, then export the leaves.
    TetsReader in(mesh);
    const TetsSummary& s = in.summary();
    RefineJobOptions o;
    o.input = mesh;
    o.output = (dir / "leaves.tets").string();
    o.threads = 2;
    Vec3 extent{};
    for (int a = 0; a < 3; ++a) {
        o.sphere.center[a] = 0.5 * (s.bbox_min[a] + s.bbox_max[a]);
        extent[a] = s.bbox_max[a] - s.bbox_min[a];
    }
    o.sphere.radius = 0.3 * std::min({extent[0], extent[1], extent[2]});
    o.limits.min_length = 0.02 * std::max({extent[0], extent[1], extent[2]});
    const RefineJobResult refined = run_refine_job(o);
    REQUIRE(refined.counters.leaves > 2 * s.tet_count);

    test::require_verified(o.output, mesh);

    const auto leaves = canonical_mesh(o.output);
    for (const std::string ext : {".vtu", ".msh", ".mesh"}) {
        INFO(ext);
        const std::string out = (dir / ("leaves" + ext)).string();
        export_file(o.output, out);
        REQUIRE(fs::exists(out));
        CHECK_FALSE(fs::exists(out + ".partial"));
        // Counts as meshio sees them: every point once (shared, not duplicated).
        TetsReader leaf_file(o.output);
        const std::string counts = meshio_counts(out);
        const std::string tets_count = std::to_string(leaf_file.summary().tet_count);
        CHECK(counts.substr(counts.find(' ') + 1) == tets_count);
        // Re-imported, the same mesh.
        const std::string back = (dir / ("back" + std::string(ext.substr(1)) + ".tets")).string();
        const ImportReport r = import_file(out, back);
        CHECK(r.vertices == std::stoull(counts.substr(0, counts.find(' '))));
        CHECK(r.nodes == r.vertices);                    // no duplicate or unused points
        CHECK(same_mesh(canonical_mesh(back), leaves, 0.0));  // 17 digits: exact
    }
    // gmsh reads the .msh with the same counts.
    const auto g = test::run("gmsh -v 2 " + (dir / "leaves.msh").string() + " -0 -o " + (dir / "g.msh").string() +
                             " -format msh22 && grep -A1 '^\\$Elements' " + (dir / "g.msh").string());
    INFO(g.output);
    REQUIRE(g.status == 0);
    CHECK_THAT(g.output, Catch::Contains(std::to_string(refined.counters.leaves)));
    // .pvtu: pieces that VTK's reader would stitch; each piece is a valid .vtu.
    export_file(o.output, (dir / "leaves.pvtu").string());
    CHECK(fs::exists(dir / "leaves_00000.vtu"));
    std::uint64_t piece_tets = 0;
    auto piece_file = [&](int p) {
        char name[32];
        std::snprintf(name, sizeof name, "leaves_%05d.vtu", p);
        return dir / name;
    };
    for (int p = 0; fs::exists(piece_file(p)); ++p) {
        const std::string c = meshio_counts(piece_file(p).string());
        piece_tets += std::stoull(c.substr(c.find(' ') + 1));
    }
    CHECK(piece_tets == refined.counters.leaves);
    // VTK's own XML readers (what ParaView uses) read both, with the same counts.
    for (const std::string file : {"leaves.vtu", "leaves.pvtu"}) {
        INFO(file);
        const std::string reader =
            file.ends_with(".pvtu") ? "vtkXMLPUnstructuredGridReader" : "vtkXMLUnstructuredGridReader";
        const auto r = test::run("/usr/bin/python3 -c \"import vtk; r = vtk." + reader + "(); r.SetFileName('" +
                                 (dir / file).string() +
                                 "'); r.Update(); g = r.GetOutput(); print(g.GetNumberOfCells(), "
                                 "g.GetPointData().GetArray('level').GetNumberOfTuples() == g.GetNumberOfPoints())\"");
        INFO(r.output);
        REQUIRE(r.status == 0);
        CHECK_THAT(r.output, Catch::Contains(std::to_string(refined.counters.leaves) + " True"));
    }
}

TEST_CASE("import: non-tetrahedral cells are reported, bad files are clear errors", "[stream][import]") {
    const auto dir = test::work_dir("import_errors");
    SECTION("t3 mixes tetrahedra and prisms") {
        const std::string msh = test::gmsh_tutorial(dir, "t3", "-format msh41");
        const auto r = test::run(test::cli() + " import " + msh + " -o " + (dir / "t3.tets").string());
        INFO(r.output);
        CHECK(r.status == 0);
        CHECK_THAT(r.output, Catch::Contains("skipped") && Catch::Contains("prism"));
    }
    SECTION("a truncated .msh") {
        const std::string msh = test::gmsh_tutorial(dir, "t5", "-format msh41");
        fs::resize_file(msh, fs::file_size(msh) / 2);
        const auto r = test::run(test::cli() + " import " + msh + " -o " + (dir / "x.tets").string());
        CHECK(r.status != 0);
        CHECK_THAT(r.output, Catch::Contains(msh) && Catch::Contains("line"));
        CHECK_FALSE(fs::exists(dir / "x.tets"));
    }
    SECTION("a node that does not exist") {
        const std::string bad = (dir / "bad.mesh").string();
        std::ofstream(bad) << "MeshVersionFormatted 2\nDimension 3\nVertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\n"
                              "Tetrahedra\n1\n1 2 3 9 0\nEnd\n";
        CHECK_THROWS_WITH(import_file(bad, (dir / "bad.tets").string()),
                          Catch::Contains(bad) && Catch::Contains("line 11") && Catch::Contains("vertex 9"));
    }
    SECTION("a degenerate tetrahedron") {
        const std::string bad = (dir / "flat.mesh").string();
        std::ofstream(bad) << "MeshVersionFormatted 2\nDimension 3\nVertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n1 1 0 0\n"
                              "Tetrahedra\n1\n1 2 3 4 0\nEnd\n";
        CHECK_THROWS_WITH(import_file(bad, (dir / "flat.tets").string()), Catch::Contains("degenerate"));
    }
    SECTION("an unknown format") {
        const std::string bad = (dir / "mesh.obj").string();
        std::ofstream(bad) << "v 0 0 0\n";
        CHECK_THROWS_WITH(import_file(bad, (dir / "obj.tets").string()), Catch::Contains("unknown input format"));
    }
}

TEST_CASE("refine: gmsh's meshes refined with several criteria stay conforming", "[stream][refine_job]") {
    const auto dir = test::work_dir("refine_gmsh_meshes");
    for (const std::string name : {"t5", "t16"}) {
        INFO(name);
        const std::string msh = test::gmsh_tutorial(dir, name, "-format msh41");
        const std::string mesh = (dir / (name + ".tets")).string();
        import_file(msh, mesh, 1500);
        const TetsSummary s = TetsReader(mesh).summary();
        double size = 0;
        Vec3 mid{};
        for (int a = 0; a < 3; ++a) {
            size = std::max(size, s.bbox_max[a] - s.bbox_min[a]);
            mid[a] = 0.5 * (s.bbox_min[a] + s.bbox_max[a]);
        }
        struct Variant {
            const char* what;
            double radius, min_length, max_length;
            std::uint32_t max_level;
        };
        const Variant variants[] = {{"surface of a small sphere", 0.2, 0.01, INFINITY, 30},
                                    {"uniform by maximum length", 10.0, 0.0, 0.08, 30},
                                    {"surface, two levels at most", 0.35, 0.0, INFINITY, 2}};
        for (const Variant& v : variants) {
            INFO(v.what);
            RefineJobOptions o;
            o.input = mesh;
            o.output = (dir / (name + "_leaves.tets")).string();
            o.threads = 2;
            o.sphere.center = mid;
            o.sphere.radius = v.radius * size;
            o.limits.min_length = v.min_length * size;
            o.limits.max_length = v.max_length * size;
            o.limits.max_level = v.max_level;
            const RefineJobResult r = run_refine_job(o);
            CHECK(r.counters.leaves > s.tet_count);
            CHECK(test::require_verified(o.output, mesh).volume == Approx(s.volume).epsilon(1e-12));
        }
    }
}

TEST_CASE("import_export: a damaged file's bytes are quoted escaped, and a .vtu's integer arrays must be whole",
          "[stream][import][reliability]") {
    const auto dir = test::work_dir("import_escaped");
    const auto write = [&](const std::string& name, const std::string& text) {
        std::ofstream(dir / name, std::ios::binary) << text;
        return (dir / name).string();
    };
    ImportOptions o;
    o.output = (dir / "x.tets").string();
    o.input = write("junk.mesh", std::string("MeshVersionFormatted 2\nDimension 3\nVertices\n\x1b[31m\x07\xff\n"));
    try {
        import_mesh(o);
        FAIL("accepted");
    } catch (const FormatError& e) {
        const std::string what = e.what();
        CHECK(what.find('\x1b') == std::string::npos);
        CHECK(what.find('\x07') == std::string::npos);
    }
    const std::string head =
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
        "<UnstructuredGrid>\n<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">\n<Points>\n"
        "<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">0 0 0 1 0 0 0 1 0 0 0 1</DataArray>\n"
        "</Points>\n<Cells>\n";
    const std::string tail = "</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
    const struct {
        std::string connectivity, offsets, message;
    } cases[] = {
        {"0 1.5 2 3", "4", "connectivity value 1 is not a whole number"},
        {"0 1 2 3", "4.7", "offsets value 0 is not a whole number"},
        {"0 1 2 3", "99999999999", "offsets value 0 is not a whole number"},
        {"0 1 2 7", "4", "connectivity value 3 is not a whole number"},
    };
    // Only cells of 4 nodes that say they are second-order tetrahedra (10
    // nodes): refused, naming the cell type.
    o.input = write("quadratic.vtu", head +
                                         "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">0 1 2 3"
                                         "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">4"
                                         "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">24"
                                         "</DataArray>\n" +
                                         tail);
    CHECK_THROWS_WITH(import_mesh(o), Catch::Contains("quadratic.vtu: no tetrahedra (1 other cells: VTK cell "
                                                      "type 24 (quadratic tetra): 1)"));
    CHECK_FALSE(fs::exists(o.output));
    for (const auto& c : cases) {
        INFO(c.connectivity << " / " << c.offsets);
        o.input = write("bad.vtu", head + "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">" +
                                       c.connectivity + "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" "
                                       "format=\"ascii\">" + c.offsets +
                                       "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">10"
                                       "</DataArray>\n" + tail);
        CHECK_THROWS_WITH(import_mesh(o), Catch::Contains("bad.vtu") && Catch::Contains(c.message));
        CHECK_FALSE(fs::exists(o.output));
    }
}

TEST_CASE("import: a mesh in any units within +-1e75 imports alike, beyond, or too small, it is refused",
          "[stream][import][reliability]") {
    const auto dir = test::work_dir("import_scales");
    // Two tetrahedra, one of each orientation, scaled by s.
    auto write = [&](const std::string& s) {
        const std::string path = (dir / ("m" + s + ".msh")).string();
        std::ofstream(path) << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n5\n1 0 0 0\n2 " << s << " 0 0\n3 0 " << s
                            << " 0\n4 0 0 " << s << "\n5 " << s << " " << s << " " << s
                            << "\n$EndNodes\n$Elements\n2\n1 4 2 0 1 1 2 3 4\n2 4 2 0 1 2 3 5 4\n$EndElements\n";
        return path;
    };
    for (const char* s : {"1e-60", "1e-20", "1", "1e20", "1e75"}) {
        INFO("scale " << s);
        const std::string tets = (dir / "m.tets").string(), leaves = (dir / "l.tets").string();
        const test::Run r = test::run(test::cli() + " import " + write(s) + " -o " + tets + " --quiet");
        INFO(r.output);
        REQUIRE(r.status == 0);
        CHECK_THAT(r.output, Catch::Contains("1 reoriented"));
        REQUIRE(test::run(test::cli() + " refine " + tets + " -o " + leaves + " --max-level 3 --quiet").status == 0);
        const test::Run v = test::run(test::cli() + " verify " + leaves + " --input " + tets);
        INFO(v.output);
        CHECK(v.status == 0);
        CHECK_THAT(v.output, !Catch::Contains("nan") && !Catch::Contains("inf"));
    }
    for (const auto& [s, message] : {std::pair{"1e80", "beyond tetstream's +-1e+75 (rescale the mesh)"},
                                     std::pair{"1e300", "beyond tetstream's +-1e+75"},
                                     std::pair{"1e-80", "below the 2e-201 whose leaves keep normal doubles"},
                                     std::pair{"1e-150", "too small for a double"},
                                     std::pair{"1e-300", "too small for a double"}}) {
        INFO("scale " << s);
        const test::Run r = test::run(test::cli() + " import " + write(s) + " -o " + (dir / "x.tets").string());
        CHECK(r.status != 0);
        CHECK_THAT(r.output, Catch::Contains(message));
        CHECK_FALSE(fs::exists(dir / "x.tets"));
    }
}
