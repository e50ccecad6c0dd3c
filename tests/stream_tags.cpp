// Tests of tagged files (format 3.0, tets_file.h's OriginTags): regions,
// boundaries, element provenance and names, from the meshes users bring
// through refinement to every export, read back by gmsh, meshio and VTK.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <unordered_map>

#include "stream_check.h"
#include "tetstream/core/geometry.h"
#include "tetstream/stream/mesh_jobs.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

/// Two positive tetrahedra sharing face (1, 2, 3), in one chunk.
ChunkData two_tets() {
    ChunkData c;
    const std::array<Vec3, 5> p{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}}};
    for (std::size_t i = 0; i < p.size(); ++i)
        c.vertices.push_back(make_input_vertex(p[i], i));
    c.tets.push_back({{0, 1, 2, 3}, 0, kOwnFaces});
    c.tets.push_back({{4, 1, 3, 2}, 1, kOwnFaces});
    REQUIRE(signed_volume(p[0], p[1], p[2], p[3]) > 0);
    REQUIRE(signed_volume(p[4], p[1], p[3], p[2]) > 0);
    return c;
}

/// Runs tests/SCRIPT with Debian's Python (/usr/bin/python3 sees
/// python3-meshio, python3-vtk9 and numpy; the python3 on PATH may not).
test::Run python_script(const std::string& script, const std::string& arguments) {
    return test::run("/usr/bin/python3 " + std::string(TETSTREAM_SOURCE_DIR) + "/tests/" + script + " " + arguments);
}

/// region_measures.py's answer for a mesh file: tag: measure.
struct Measures {
    std::map<std::string, double> volumes, areas;
    std::map<std::string, double> entities;            ///< volume by Gmsh elementary entity, where the file has them
    std::map<std::string, std::pair<int, int>> names;  ///< name: (tag, dimension)
    std::uint64_t tetrahedra = 0, triangles = 0;
};

Measures measures(const std::string& mesh) {
    const test::Run r = python_script("region_measures.py", mesh);
    INFO(r.output);
    REQUIRE(r.status == 0);
    Measures m;
    std::istringstream lines(r.output);  // meshio's warnings, if any, are lines of other words
    for (std::string line; std::getline(lines, line);) {
        std::istringstream in(line);
        std::string kind, tag;
        in >> kind >> tag;
        if (kind == "volume") in >> m.volumes[tag];
        if (kind == "area") in >> m.areas[tag];
        if (kind == "entity") in >> m.entities[tag];
        if (kind == "tetrahedra") m.tetrahedra = std::stoull(tag);
        if (kind == "triangles") m.triangles = std::stoull(tag);
        if (kind == "name") {
            int dimension = 0;
            std::string name;
            in >> dimension >> std::ws;
            std::getline(in, name);
            m.names[name] = {std::stoi(tag), dimension};
        }
    }
    return m;
}

/// The same tags (and, with `entities`, the same Gmsh entities) with the
/// same measures, to `relative` of each.
void require_same_measures(const Measures& a, const Measures& b, double relative = 1e-9, bool entities = false) {
    if (entities) REQUIRE(!a.entities.empty());
    for (const auto which : {&Measures::volumes, &Measures::areas, &Measures::entities}) {
        if (which == &Measures::entities && !entities) continue;
        const auto &x = a.*which, &y = b.*which;
        REQUIRE(x.size() == y.size());
        for (const auto& [tag, value] : x) {
            INFO("tag " << tag);
            REQUIRE(y.count(tag));
            CHECK(std::fabs(y.at(tag) - value) <= relative * std::fabs(value));
        }
    }
}

/// Each input element's volume, and the leaves' volume summed by the
/// element they name: the old-to-new map, from the files.
std::map<std::uint64_t, double> volume_by_element(const std::string& path) {
    std::map<std::uint64_t, double> v;
    TetsReader r(path);
    REQUIRE(r.header().tagged);
    ChunkData c;
    for (std::uint64_t k = 0; k < r.chunk_count(); ++k) {
        r.read_chunk(k, c);
        for (std::size_t t = 0; t < c.tets.size(); ++t) {
            const auto& x = c.tets[t].v;
            v[tags_of(c, t).element] += signed_volume(c.vertices[x[0]].position, c.vertices[x[1]].position,
                                                      c.vertices[x[2]].position, c.vertices[x[3]].position);
        }
    }
    return v;
}

}  // namespace

TEST_CASE("tags: a tagged chunk and its tag list round-trip, and the format refuses what it cannot hold",
          "[stream][tags][tets_file]") {
    const auto dir = test::work_dir("tags_format");
    ChunkData c = two_tets();
    OriginTags a;
    a.origin = 0;
    a.region = 3;
    a.element = (std::uint64_t(1) << 40) + 5;  // 64-bit element numbers
    a.faces = {9, 0, 5, 0};                    // face 0, (1, 2, 3), is shared with the second tetrahedron
    a.twins = 1;
    OriginTags b;
    b.origin = 1;
    b.region = 4;
    b.element = 6;
    b.faces = {9, 0, 0, 0};  // its face 0, opposite vertex 4: the same face (1, 3, 2)
    b.twins = 1;
    c.origins = {a, b};
    TetsHeader h;
    h.tagged = true;
    h.tag_names = {{2, 5, "outer"}, {2, 9, "between"}, {3, 3, "left"}, {3, 4, ""}};
    const std::string file = (dir / "tagged.tets").string();
    {
        TetsWriter w(file, h);
        w.append_chunk(c);
        w.finish();
    }
    TetsReader r(file);
    CHECK(r.header().version_major == 3);
    CHECK(r.header().tagged);
    CHECK(r.header().tag_names == h.tag_names);
    ChunkData back;
    r.read_chunk(0, back);
    CHECK(back.origins == c.origins);
    // A tetrahedron's own tags, as a refinement hands them to its leaves.
    const OriginTags own = tags_of(back, 1);
    CHECK(own.region == 4);
    CHECK(own.element == 6);
    CHECK(own.faces == std::array<std::uint32_t, 4>{9, 0, 0, 0});
    CHECK(own.twins == 1);

    SECTION("an untagged file is version 2.0, as before") {
        const std::string plain = (dir / "plain.tets").string();
        TetsWriter w(plain, TetsHeader{});
        c.origins.clear();
        w.append_chunk(c);
        w.finish();
        CHECK(TetsReader(plain).header().version_major == 2);
    }
    SECTION("a record whose origin has no entry, or entries out of order, are refused by the writer") {
        TetsWriter w((dir / "bad.tets").string(), h);
        c.origins = {a};
        CHECK_THROWS_WITH(w.append_chunk(c), Catch::Contains("origin 1 has no entry"));
        c.origins = {b, a};
        CHECK_THROWS_WITH(w.append_chunk(c), Catch::Contains("out of order"));
    }
    SECTION("a tag list out of order, a tag 0, a dimension other than 2 or 3, and version 1 are refused") {
        for (const std::vector<TagName>& names :
             std::vector<std::vector<TagName>>{{{3, 4, ""}, {3, 3, ""}}, {{3, 0, ""}}, {{1, 4, ""}}}) {
            TetsHeader bad = h;
            bad.tag_names = names;
            CHECK_THROWS_AS(TetsWriter((dir / "bad.tets").string(), bad), SettingError);
        }
        TetsHeader old = h;
        old.version_major = 1;
        CHECK_THROWS_WITH(TetsWriter((dir / "bad.tets").string(), old), Catch::Contains("version 3"));
    }
    SECTION("cell values: version 3.1, each entry's bit for bit; non-finite, too many or repeated refused") {
        TetsHeader with = h;
        with.cell_names = {"density", "w.x", "w.y", "w.z", "e", "f", "g", "h"};
        c.origins[0].cells = {0.1, -1e300, 5e-324, 0, 1, 2, 3, 4};  // subnormal, huge, zero
        c.origins[1].cells = {1.0 / 3, 7, 8, 9, 10, 11, 12, -0.0};
        const std::string cells = (dir / "cells.tets").string();
        {
            TetsWriter w(cells, with);
            w.append_chunk(c);
            w.finish();
        }
        TetsReader rc(cells);
        CHECK(rc.header().version_major == 3);
        CHECK(rc.header().version_minor == 1);
        CHECK(rc.header().cell_names == with.cell_names);
        rc.read_chunk(0, back);
        REQUIRE(back.origins.size() == 2);
        CHECK(std::memcmp(back.origins[0].cells.data(), c.origins[0].cells.data(), sizeof(double) * 8) == 0);
        CHECK(std::memcmp(back.origins[1].cells.data(), c.origins[1].cells.data(), sizeof(double) * 8) == 0);
        CHECK(tags_of(back, 1).cells == c.origins[1].cells);  // what a refinement hands to the leaves
        CHECK_THAT(describe(cells, false), Catch::Contains("format 3.1") && Catch::Contains("cell values    8"));
        {  // a value not finite, or one past the names, is refused by the writer
            TetsWriter w((dir / "bad.tets").string(), with);
            c.origins[1].cells[2] = std::nan("");
            CHECK_THROWS_WITH(w.append_chunk(c), Catch::Contains("cell value 2 not finite"));
            TetsHeader fewer = with;
            fewer.cell_names.resize(2);
            TetsWriter few((dir / "bad.tets").string(), fewer);
            c.origins[1].cells[2] = 8;
            CHECK_THROWS_WITH(few.append_chunk(c), Catch::Contains("cell value 2 past the file's 2"));
        }
        for (const std::vector<std::string>& names :
             std::vector<std::vector<std::string>>{{"a", "b", "c", "d", "e", "f", "g", "h", "i"}, {"a", "a"}, {""}}) {
            TetsHeader bad = h;
            bad.cell_names = names;
            CHECK_THROWS_AS(TetsWriter((dir / "bad.tets").string(), bad), SettingError);
        }
        TetsHeader untagged;
        untagged.cell_names = {"density"};
        CHECK_THROWS_WITH(TetsWriter((dir / "bad.tets").string(), untagged), Catch::Contains("tagged"));
        // A 3.0 file is read without cell values; the values of every entry
        // are in the chunk's size bounds.
        CHECK(TetsReader(file).header().cell_names.empty());
        CHECK(std::filesystem::file_size(cells) > std::filesystem::file_size(file) + 2 * 8 * 8);
    }
    SECTION("a damaged tag list is refused by name") {
        std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(512 + 20);  // inside the first name
        f.put('#');
        f.close();
        CHECK_THROWS_WITH(TetsReader(file), Catch::Contains("tag list") && Catch::Contains("damaged"));
    }
}

TEST_CASE(
    "tags: a gmsh box with an inner ball keeps its regions, boundaries, names and elements through refine, "
    "shards, a second refinement, smoothing and every export",
    "[stream][tags][import][export][cli]") {
    const auto dir = test::work_dir("tags_gmsh_ball");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    const std::string msh = test::gmsh_ball(dir, "-format msh41");
    const Measures input = measures(msh);
    REQUIRE(input.volumes.size() == 2);
    REQUIRE(input.areas.size() == 4);
    REQUIRE(input.entities.size() == 2);  // Gmsh's elementary volumes (not the physical tags)
    REQUIRE(input.entities.count("7") + input.entities.count("8") == 0);

    const test::Run imported = test::run(cli + " import " + msh + " -o ball.tets --chunk-tets 300 --quiet");
    INFO(imported.output);
    REQUIRE(imported.status == 0);
    CHECK_THAT(imported.output, Catch::Contains("2 regions, 4 boundaries; " + std::to_string(input.triangles) +
                                                " tagged triangles on tetrahedra's faces"));
    const test::Run info = test::run(cli + " info ball.tets");
    CHECK_THAT(info.output, Catch::Contains("format 3.1") && Catch::Contains("cell values    1 (gmsh:geometrical)") &&
                                Catch::Contains("regions        7 (ball), 8 (shell)") &&
                                Catch::Contains("boundaries     21 (sphere), 22 (inlet), 23 (outlet), 24 (walls)"));

    // Refined about the ball's surface: the leaves crowd the sphere between
    // the two regions, whose tagged faces both of its sides carry.
    REQUIRE(test::run(cli + " grid sphere --center 1 0.5 0.5 --radius 0.3 --voxel 0.01 -o ball.vdb").status == 0);
    const std::string refine = " --grid ball.vdb --split crossing --min-length 0.02 --threads 2 --quiet";
    REQUIRE(test::run(cli + " refine ball.tets -o leaves.tets" + refine).status == 0);
    TetsReader leaves((dir / "leaves.tets").string());
    REQUIRE(leaves.summary().tet_count > 8 * input.tetrahedra);  // 23,142 from 1,443
    test::require_verified((dir / "leaves.tets").string(), (dir / "ball.tets").string());
    {  // verify --input checks the leaves' tags against the input's: one region changed is found
        std::uint32_t changed = 0;
        test::rewrite_chunks((dir / "ball.tets").string(), (dir / "other_tags.tets").string(),
                             [&](std::uint64_t k, ChunkData& c) {
                                 if (k != 1) return;
                                 c.origins[5].region = c.origins[5].region == 7 ? 8 : 7;
                                 changed = c.origins[5].origin;
                             });
        const test::Run v = test::run(cli + " verify leaves.tets --input other_tags.tets");
        INFO(v.output);
        CHECK(v.status != 0);
        CHECK_THAT(v.output, Catch::Contains("other_tags.tets: input chunk 1, tetrahedron " + std::to_string(changed) +
                                             " has element") &&
                                 Catch::Contains("its leaves in leaf chunk"));
    }

    // Every element's leaves fill exactly its volume: the old-to-new map.
    const auto before = volume_by_element((dir / "ball.tets").string());
    const auto after = volume_by_element((dir / "leaves.tets").string());
    REQUIRE(before.size() == input.tetrahedra);
    REQUIRE(after.size() == before.size());
    for (const auto& [element, volume] : before)
        REQUIRE(std::fabs(after.at(element) - volume) <= 1e-12 * volume + 1e-15);

    Measures leaf_measures;
    for (const std::string ext : {".msh", ".mesh", ".vtu", ".vtkhdf"}) {
        INFO(ext);
        const std::string out = (dir / ("leaves" + ext)).string();
        const std::string pieces = ext == ".vtkhdf" ? " --chunks-per-piece 2" : "";  // partitions
        REQUIRE(test::run(cli + " export leaves.tets -o " + out + pieces + " --quiet").status == 0);
        const Measures m = measures(out);
        require_same_measures(input, m, 1e-9, ext != ".mesh");  // MEDIT's has no entities
        CHECK(m.tetrahedra == leaves.summary().tet_count);
        CHECK(m.triangles > input.triangles);  // the tagged faces, split with their leaves
        if (ext == ".msh") {
            CHECK(m.names == input.names);  // Gmsh's physical names, with their tags
            leaf_measures = m;
        }
        if (ext == ".mesh") CHECK(m.triangles == leaf_measures.triangles);  // the ball's sphere once, not twice
    }
    // The .msh names each element's input element ($ElementData
    // "element"), and import reads it back: the old-to-new map survives,
    // and each element's Gmsh entity (its block's).
    const auto entities = test::value_by_element((dir / "leaves.tets").string(), 0);
    CHECK(entities == test::value_by_element((dir / "ball.tets").string(), 0));
    {
        REQUIRE(test::run(cli + " import leaves.msh -o from_msh.tets --quiet").status == 0);
        const auto back = volume_by_element((dir / "from_msh.tets").string());
        REQUIRE(back.size() == before.size());
        for (const auto& [element, volume] : before)
            REQUIRE(std::fabs(back.at(element) - volume) <= 1e-12 * volume + 1e-15);
        CHECK(test::value_by_element((dir / "from_msh.tets").string(), 0) == entities);
    }
    {  // values that cannot be entities (not whole, or one in two regions) go as $ElementData, and come back
        for (const bool whole : {false, true}) {
            INFO("whole " << whole);
            test::rewrite_chunks((dir / "ball.tets").string(), (dir / "odd.tets").string(),
                                 [&](std::uint64_t, ChunkData& c) {
                                     for (OriginTags& o : c.origins)
                                         o.cells[0] = whole ? 5 : 0.25 * double(o.element % 7);
                                 });
            REQUIRE(test::run(cli + " export odd.tets -o odd.msh --quiet").status == 0);
            REQUIRE(test::run(cli + " import odd.msh -o odd_back.tets --quiet").status == 0);
            CHECK(test::value_by_element((dir / "odd_back.tets").string(), 0) ==
                  test::value_by_element((dir / "odd.tets").string(), 0));
            require_same_measures(input, measures((dir / "odd.msh").string()));  // regions by region
        }
    }
    // gmsh itself reads the .msh, physical groups and names included.
    const test::Run g = test::run("cd " + dir.string() +
                                  " && gmsh -v 2 leaves.msh -0 -o g.msh -format msh22 && grep -A7 PhysicalNames g.msh "
                                  "&& grep -A1 '^\\$Elements' g.msh");
    INFO(g.output);
    REQUIRE(g.status == 0);
    CHECK_THAT(g.output, Catch::Contains(std::to_string(leaf_measures.tetrahedra + leaf_measures.triangles)) &&
                             Catch::Contains("3 7 \"ball\"") && Catch::Contains("2 24 \"walls\""));
    // VTK's readers (ParaView's) read the region and element arrays of the
    // .vtu and of a .pvtu's pieces, one value a cell.
    REQUIRE(test::run(cli + " export leaves.tets -o leaves.pvtu --chunks-per-piece 2 --quiet").status == 0);
    for (const std::string file : {"leaves.vtu", "leaves.pvtu", "leaves.vtkhdf"}) {
        const std::string reader = file.ends_with(".pvtu")     ? "vtkXMLPUnstructuredGridReader"
                                   : file.ends_with(".vtkhdf") ? "vtkHDFReader"
                                                               : "vtkXMLUnstructuredGridReader";
        const test::Run r = test::run(
            "/usr/bin/python3 -c \"import vtk; r = vtk." + reader + "(); r.SetFileName('" + (dir / file).string() +
            "'); r.Update(); g = r.GetOutput(); d = g.GetCellData(); print(g.GetNumberOfCells(), "
            "d.GetArray('region').GetNumberOfTuples(), d.GetArray('element').GetNumberOfTuples(), "
            "d.GetArray('region').GetRange())\"");
        INFO(r.output);
        REQUIRE(r.status == 0);
        const std::string cells = std::to_string(leaf_measures.tetrahedra + leaf_measures.triangles);
        CHECK_THAT(r.output, Catch::Contains(cells + " " + cells + " " + cells + " (7.0, 24.0)"));
    }

    // (No SECTIONs: each would run all of the above again.)
    {  // a second refinement and a sharded dataset keep them
        REQUIRE(test::run(cli + " refine leaves.tets -o again.tets --max-level 1 --threads 2 --quiet").status == 0);
        REQUIRE(test::run(cli + " export again.tets -o again.msh --quiet").status == 0);
        const Measures again = measures((dir / "again.msh").string());
        require_same_measures(input, again, 1e-9, true);
        CHECK(again.names == input.names);
        CHECK(again.triangles > leaf_measures.triangles);
        CHECK(volume_by_element((dir / "again.tets").string()).size() == before.size());
        for (const std::string shard : {"1/2", "0/2"})
            REQUIRE(test::run(cli + " refine ball.tets -o ds" + refine + " --shard " + shard).status == 0);
        CHECK(test::content_digest((dir / "ds").string()) == test::content_digest((dir / "leaves.tets").string()));
        REQUIRE(test::run(cli + " export ds -o ds.mesh --quiet").status == 0);
        require_same_measures(input, measures((dir / "ds.mesh").string()));
        // A dataset's .vtkhdf: a partition a part, one file.
        const test::Run hdf = test::run(cli + " export ds -o ds.vtkhdf");
        INFO(hdf.output);
        REQUIRE(hdf.status == 0);
        CHECK_THAT(hdf.output,
                   Catch::Contains(std::to_string(TetsReader((dir / "ds").string()).parts().size()) + " pieces"));
        const Measures ds = measures((dir / "ds.vtkhdf").string());
        require_same_measures(input, ds, 1e-9, true);
        CHECK(ds.tetrahedra == leaf_measures.tetrahedra);
        CHECK(ds.triangles == leaf_measures.triangles);
    }
    {  // smoothing keeps every leaf's tags
        REQUIRE(test::run(cli + " smooth leaves.tets -o smooth.tets --quiet").status == 0);
        REQUIRE(test::run(cli + " export smooth.tets -o smooth.msh --quiet").status == 0);
        const Measures smooth = measures((dir / "smooth.msh").string());
        CHECK(smooth.names == input.names);
        CHECK(smooth.entities.size() == input.entities.size());
        CHECK(smooth.tetrahedra == leaf_measures.tetrahedra);
        CHECK(smooth.triangles == leaf_measures.triangles);
        // The input's vertices stay where they are, and so the planar ends.
        CHECK(std::fabs(smooth.areas.at("22") - 1.0) < 1e-9);
    }
}

TEST_CASE("tags: every flavour of the gmsh mesh imports the same tags", "[stream][tags][import]") {
    const auto dir = test::work_dir("tags_flavours");
    const Measures reference = measures(test::gmsh_ball(dir, "-format msh41"));
    for (const std::string options : {"-format msh41 -bin", "-format msh22", "-format msh22 -bin",
                                      "-format mesh -setnumber Mesh.SaveElementTagType 2"}) {
        INFO(options);
        const std::string file = test::gmsh_ball(dir, options);
        std::string input = file;
        const bool medit = options.find("mesh ") != std::string::npos;  // references: the physical tags
        if (medit) {
            input = file.substr(0, file.size() - 4) + ".mesh";
            fs::rename(file, input);
        }
        const std::string tets = (dir / "flavour.tets").string();
        ImportOptions o;
        o.input = input;
        o.output = tets;
        const ImportReport r = import_mesh(o);
        CHECK(r.unmatched_triangles == 0);
        CHECK(r.boundary_triangles == reference.triangles);
        ExportOptions e;
        e.input = tets;
        e.output = (dir / "flavour.msh").string();
        export_mesh(e);
        const Measures m = measures(e.output);
        require_same_measures(reference, m, 1e-12, !medit);  // MEDIT has no entities
        if (!medit) CHECK(m.names == reference.names);       // nor names
        CHECK(r.cell_values == (medit ? std::vector<std::string>{} : std::vector<std::string>{kGmshEntityCellValue}));
    }
}

TEST_CASE("tags: MEDIT references and triangles, interior surfaces once, and triangles on no face reported",
          "[stream][tags][import][export]") {
    const auto dir = test::work_dir("tags_medit");
    const std::string mesh = (dir / "two.mesh").string();
    // Two tetrahedra (references 3 and 4) sharing face 2 3 4; triangles: the
    // shared face (9), an outer face (5), one on no face (6), one untagged.
    std::ofstream(mesh) << "MeshVersionFormatted 2\nDimension 3\nVertices\n5\n"
                           "0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\n1 1 1 0\n"
                           "Tetrahedra\n2\n1 2 3 4 3\n5 2 4 3 4\n"
                           "Triangles\n4\n2 3 4 9\n1 2 3 5\n1 2 5 6\n1 3 4 0\nEnd\n";
    ImportOptions o;
    o.input = mesh;
    o.output = (dir / "two.tets").string();
    const ImportReport r = import_mesh(o);
    CHECK(r.regions == 2);
    CHECK(r.boundaries == 2);
    CHECK(r.boundary_triangles == 2);
    CHECK(r.unmatched_triangles == 1);
    CHECK(r.other_cells == 1);  // the untagged triangle
    for (const std::string ext : {".mesh", ".vtu", ".msh"}) {
        INFO(ext);
        ExportOptions e;
        e.input = o.output;
        e.output = (dir / ("out" + ext)).string();
        export_mesh(e);
        const Measures m = measures(e.output);
        CHECK(m.tetrahedra == 2);
        CHECK(m.triangles == 2);  // the shared face once
        CHECK(std::fabs(m.areas.at("9") - std::sqrt(3.0) / 2) < 1e-15);
        CHECK(std::fabs(m.areas.at("5") - 0.5) < 1e-15);
        CHECK(std::fabs(m.volumes.at("3") - 1.0 / 6) < 1e-15);
        CHECK(std::fabs(m.volumes.at("4") - 1.0 / 3) < 1e-15);
    }
    // The .vtu's region and element arrays come back on import: the same tags.
    ImportOptions back;
    back.input = (dir / "out.vtu").string();
    back.output = (dir / "back.tets").string();
    const ImportReport b = import_mesh(back);
    CHECK(b.regions == 2);
    CHECK(b.boundary_triangles == 2);
    ChunkData c;
    TetsReader(back.output).read_chunk(0, c);
    std::map<std::uint32_t, std::uint64_t> element_of_region;
    for (std::size_t t = 0; t < c.tets.size(); ++t)
        element_of_region[tags_of(c, t).region] = tags_of(c, t).element;
    CHECK(element_of_region == std::map<std::uint32_t, std::uint64_t>{{3, 1}, {4, 2}});
}

TEST_CASE(
    "fields: point data is carried, linear at every new vertex to 1e-12 and the same bits in every chunk, and "
    "levels come back from every export",
    "[stream][tags][fields][import][export]") {
    const auto dir = test::work_dir("fields_linear");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    const std::string msh = test::gmsh_ball(dir, "-format msh41");
    // The gmsh mesh with a linear vector field v(x) = A x + b as ASCII
    // point data to 17 digits, and the physical groups as the region array.
    const test::Run w = python_script("linear_field_vtu.py", msh + " " + (dir / "field.vtu").string());
    INFO(w.output);
    REQUIRE(w.status == 0);
    const test::Run imported = test::run(cli + " import field.vtu -o field.tets --chunk-tets 200 --quiet");
    INFO(imported.output);
    REQUIRE(imported.status == 0);
    CHECK_THAT(imported.output, Catch::Contains("point data: v.x, v.y, v.z") && Catch::Contains("2 regions"));
    REQUIRE(test::run(cli + " grid sphere --center 1 0.5 0.5 --radius 0.3 --voxel 0.01 -o ball.vdb").status == 0);
    const test::Run refined = test::run(cli +
                                        " refine field.tets -o leaves.tets --grid ball.vdb --split crossing "
                                        "--min-length 0.02 --threads 2 --quiet");
    INFO(refined.output);
    REQUIRE(refined.status == 0);

    TetsReader r((dir / "leaves.tets").string());
    REQUIRE(r.header().attribute_count == 4);  // the grid's samples, then v carried
    CHECK(r.header().attribute_names[0] == "surface");
    CHECK(r.header().attribute_names[1] == "v.x");
    CHECK(r.header().attribute_names[3] == "v.z");
    std::unordered_map<VertexKey, std::array<double, kMaxVertexAttributes>, VertexKeyHash> seen;
    std::uint64_t new_vertices = 0, repeated = 0;
    double worst = 0;
    ChunkData c;
    for (std::uint64_t k = 0; k < r.chunk_count(); ++k) {
        r.read_chunk(k, c);
        for (const Vertex& v : c.vertices) {
            const Vec3& p = v.position;
            const std::array<double, 3> exact{1.5 * p[0] - 2 * p[1] + 0.25, 3 * p[2] + 1e3, -p[0] + p[1] + p[2] - 7};
            for (int i = 0; i < 3; ++i)
                worst = std::max(worst, std::fabs(v.attributes[1 + i] - exact[i]) /
                                            std::max({std::fabs(exact[i]), std::fabs(p[0]), std::fabs(p[1]), 1.0}));
            new_vertices += v.level > 0;
            auto [it, fresh] = seen.try_emplace(v.key, v.attributes);
            if (!fresh) {
                ++repeated;
                REQUIRE(std::memcmp(it->second.data(), v.attributes.data(), sizeof v.attributes) == 0);
            }
        }
    }
    INFO("worst relative error " << worst);
    CHECK(worst <= 1e-12);
    CHECK(new_vertices > 1000);
    CHECK(repeated > 100);  // vertices on chunk seams, stored in each chunk

    // (No SECTIONs: each would run all of the above again.)
    {  // more attributes than a vertex holds are refused by name
        REQUIRE(test::run(cli + " grid sphere --center 1 0.5 0.5 --radius 0.2 --voxel 0.01 --name other "
                                "-o other.vdb")
                    .status == 0);
        const test::Run again =
            test::run(cli + " refine leaves.tets -o more.tets --grid other.vdb --split crossing --quiet");
        CHECK(again.status != 0);
        CHECK_THAT(again.output, Catch::Contains("at most 4"));
    }
    {  // levels and fields come back from .vtu, .msh and .mesh
        std::map<std::array<double, 3>, std::uint32_t> level_at;
        std::map<std::array<double, 3>, double> vx_at;
        for (std::uint64_t k = 0; k < r.chunk_count(); ++k) {
            r.read_chunk(k, c);
            for (const Vertex& v : c.vertices) {
                level_at[v.position] = v.level;
                vx_at[v.position] = v.attributes[1];
            }
        }
        for (const std::string ext : {".vtu", ".msh", ".mesh"}) {
            INFO(ext);
            REQUIRE(test::run(cli + " export leaves.tets -o out" + ext + " --quiet").status == 0);
            const test::Run back = test::run(cli + " import out" + ext + " -o back.tets --quiet");
            INFO(back.output);
            REQUIRE(back.status == 0);
            CHECK_THAT(back.output, Catch::Contains("the vertices' levels"));
            TetsReader b((dir / "back.tets").string());
            const bool fields = ext != ".mesh";                       // MEDIT has no point data
            CHECK(b.header().attribute_count == (fields ? 4u : 0u));  // surface, v.x, v.y, v.z; the level is none
            std::uint64_t checked = 0;
            for (std::uint64_t k = 0; k < b.chunk_count(); ++k) {
                b.read_chunk(k, c);
                for (const Vertex& v : c.vertices) {
                    REQUIRE(level_at.count(v.position));
                    CHECK(v.level == level_at[v.position]);
                    if (fields) CHECK(v.attributes[1] == vx_at[v.position]);  // 17 digits or binary: exact
                    ++checked;
                }
            }
            CHECK(checked >= level_at.size());
        }
        // gmsh and meshio read what carries them.
        const test::Run g = test::run("cd " + dir.string() +
                                      " && gmsh -v 2 out.msh -0 -o g.msh -format msh22 && "
                                      "grep -c NodeData g.msh; /usr/bin/python3 -c \"import meshio; "
                                      "m = meshio.read('out.mesh'); n = meshio.read('out.msh'); "
                                      "print(sorted(n.point_data), len(m.points))\"");
        INFO(g.output);
        CHECK_THAT(g.output, Catch::Contains("'level', 'surface', 'v.x', 'v.y', 'v.z'"));
    }
    {  // VTK reads the fields and levels of a .vtkhdf, every partition's
        REQUIRE(test::run(cli + " export leaves.tets -o out.vtkhdf --chunks-per-piece 3 --quiet").status == 0);
        const test::Run v = test::run(
            "cd " + dir.string() +
            " && /usr/bin/python3 -c \"import numpy as np\n"
            "from vtkmodules.vtkIOHDF import vtkHDFReader\n"
            "from vtkmodules.util.numpy_support import vtk_to_numpy as n\n"
            "r = vtkHDFReader(); r.SetFileName('out.vtkhdf'); r.Update(); g = r.GetOutput(); d = g.GetPointData()\n"
            "p = n(g.GetPoints().GetData()); x, y, z = p[:, 0], p[:, 1], p[:, 2]\n"
            "exact = [1.5 * x - 2 * y + 0.25, 3 * z + 1e3, -x + y + z - 7]\n"
            "scale = np.maximum.reduce([np.abs(x), np.abs(y), np.ones(len(x))])\n"
            "worst = max(np.max(np.abs(n(d.GetArray('v.' + c)) - e) / np.maximum(np.abs(e), scale)) "
            "for c, e in zip('xyz', exact))\n"
            "levels = n(d.GetArray('level'))\n"
            "print('points', len(p), "
            "'worst', worst, 'levels', levels.min(), levels.max(), 'arrays', d.GetNumberOfArrays())\"");
        INFO(v.output);
        REQUIRE(v.status == 0);
        std::istringstream words(v.output.substr(v.output.find("points")));
        std::string word;
        std::uint64_t points = 0;
        double worst_read = 1;
        int lowest = -1, highest = -1, arrays = 0;
        words >> word >> points >> word >> worst_read >> word >> lowest >> highest >> word >> arrays;
        CHECK(points >= seen.size());  // each partition has its own points
        CHECK(worst_read <= 1e-12);
        CHECK(lowest == 0);
        CHECK(highest > 0);
        CHECK(arrays == 5);  // level, surface, v.x, v.y, v.z
    }
}

namespace {

/// linear_field_vtu.py's cell data of input cell e: density, w.x, w.y, w.z.
std::array<double, 4> cell_data_of(std::uint64_t e) {
    const double x = static_cast<double>(e);
    return {0.5 + x / 3, x, -x / 7, 1e3 + x / 9};
}

/// The tetrahedra of a tagged file whose cell values are not their input
/// cell's (by the element they name), and the tetrahedra checked. An
/// import of a .msh has the entities first (export wrote them by region).
std::pair<std::uint64_t, std::uint64_t> wrong_cell_values(const std::string& path, bool entities = false) {
    TetsReader r(path);
    std::vector<std::string> names{"density", "w.x", "w.y", "w.z"};
    if (entities) names.insert(names.begin(), kGmshEntityCellValue);
    REQUIRE(r.header().cell_names == names);
    const std::size_t first = entities ? 1 : 0;
    ChunkData c;
    std::uint64_t wrong = 0, checked = 0;
    for (std::uint64_t k = 0; k < r.chunk_count(); ++k) {
        r.read_chunk(k, c);
        for (std::size_t t = 0; t < c.tets.size(); ++t, ++checked) {
            const OriginTags tags = tags_of(c, t);
            const std::array<double, 4> want = cell_data_of(tags.element);
            wrong += std::memcmp(tags.cells.data() + first, want.data(), sizeof want) != 0 ||
                     tags.cells[first + 4] != 0 || (entities && tags.cells[0] != tags.region);
        }
    }
    return {wrong, checked};
}

}  // namespace

TEST_CASE(
    "cell data: every leaf has its input cell's values, bit for bit, through a second refinement, shards, "
    "smoothing, every export and import again",
    "[stream][tags][fields][import][export]") {
    const auto dir = test::work_dir("cell_data");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    const std::string msh = test::gmsh_ball(dir, "-format msh41");
    const test::Run w = python_script("linear_field_vtu.py", msh + " " + (dir / "cells.vtu").string());
    INFO(w.output);
    REQUIRE(w.status == 0);
    const test::Run imported = test::run(cli + " import cells.vtu -o cells.tets --chunk-tets 200");
    INFO(imported.output);
    REQUIRE(imported.status == 0);
    CHECK_THAT(imported.output, Catch::Contains("cell data: density, w.x, w.y, w.z"));
    CHECK_THAT(imported.output, !Catch::Contains("not carried"));
    CHECK_THAT(test::run(cli + " info cells.tets").output,
               Catch::Contains("format 3.1") && Catch::Contains("cell values    4 (density, w.x, w.y, w.z)"));
    REQUIRE(test::run(cli + " grid sphere --center 1 0.5 0.5 --radius 0.3 --voxel 0.01 -o ball.vdb").status == 0);
    const std::string refine = " --grid ball.vdb --split crossing --min-length 0.02 --threads 2 --quiet";
    REQUIRE(test::run(cli + " refine cells.tets -o leaves.tets" + refine).status == 0);
    // Again with the same grid (sampled again, not carried: four values a vertex).
    REQUIRE(test::run(cli + " refine leaves.tets -o again.tets --grid ball.vdb --split crossing --min-length 0.01 "
                            "--threads 2 --quiet")
                .status == 0);
    for (const std::string shard : {"0/2", "1/2"})
        REQUIRE(test::run(cli + " refine cells.tets -o ds" + refine + " --shard " + shard).status == 0);
    REQUIRE(test::run(cli + " smooth leaves.tets -o smooth.tets --quiet").status == 0);
    const std::uint64_t inputs = TetsReader((dir / "cells.tets").string()).summary().tet_count;
    for (const std::string file : {"cells.tets", "leaves.tets", "again.tets", "ds", "smooth.tets"}) {
        INFO(file);
        const auto [wrong, checked] = wrong_cell_values((dir / file).string());
        CHECK(wrong == 0);
        CHECK(checked >= inputs);
    }
    CHECK(test::content_digest((dir / "ds").string()) == test::content_digest((dir / "leaves.tets").string()));
    test::require_verified((dir / "again.tets").string(), (dir / "leaves.tets").string());
    {  // verify --input finds one cell value changed in the input
        test::rewrite_chunks((dir / "cells.tets").string(), (dir / "other.tets").string(),
                             [](std::uint64_t k, ChunkData& c) {
                                 if (k == 2) c.origins[7].cells[3] += 1;
                             });
        const test::Run v = test::run(cli + " verify leaves.tets --input other.tets");
        INFO(v.output);
        CHECK(v.status != 0);
        CHECK_THAT(v.output,
                   Catch::Contains("other.tets: input chunk 2, tetrahedron ") && Catch::Contains(", cell values "));
    }

    // Every export writes them as cell data, one array a value, on the
    // tetrahedra and the tagged triangles (the leaf's each bounds); VTK and
    // meshio read them, and import reads them back.
    REQUIRE(test::run(cli + " export again.tets -o out.pvtu --chunks-per-piece 3 --quiet").status == 0);
    for (const std::string file : {"out.vtu", "out.msh", "out.vtkhdf", "out.pvtu"}) {
        INFO(file);
        if (file != "out.pvtu") REQUIRE(test::run(cli + " export again.tets -o " + file + " --quiet").status == 0);
        const std::string read = file == "out.msh"
                                     ? "import meshio; m = meshio.read('out.msh')\n"
                                       "c = lambda name: np.concatenate(m.cell_data[name])\n"
                                     : "from vtkmodules.util.numpy_support import vtk_to_numpy as n\n"
                                       "r = vtk." +
                                           std::string(file == "out.pvtu"     ? "vtkXMLPUnstructuredGridReader"
                                                       : file == "out.vtkhdf" ? "vtkHDFReader"
                                                                              : "vtkXMLUnstructuredGridReader") +
                                           "(); r.SetFileName('" + file +
                                           "'); r.Update(); d = r.GetOutput().GetCellData()\n"
                                           "c = lambda name: n(d.GetArray(name))\n";
        const test::Run v =
            test::run("cd " + dir.string() + " && /usr/bin/python3 -c \"import numpy as np, vtk\n" + read +
                      "e = c('element').astype(np.float64)\n"
                      "wrong = np.sum(c('density') != 0.5 + e / 3) + np.sum(c('w.x') != e) + "
                      "np.sum(c('w.y') != -e / 7) + np.sum(c('w.z') != 1e3 + e / 9)\n"
                      "print('cells', len(e), 'wrong', wrong)\"");
        INFO(v.output);
        REQUIRE(v.status == 0);
        const TetsSummary again = TetsReader((dir / "again.tets").string()).summary();
        std::istringstream words(v.output.substr(v.output.find("cells")));
        std::string word;
        std::uint64_t cells = 0, wrong = 1;
        words >> word >> cells >> word >> wrong;
        CHECK(cells > again.tet_count);  // and the tagged triangles
        CHECK(wrong == 0);
        if (file == "out.vtu" || file == "out.msh") {
            REQUIRE(test::run(cli + " import " + file + " -o back.tets --quiet").status == 0);
            CHECK(wrong_cell_values((dir / "back.tets").string(), file == "out.msh") ==
                  std::make_pair(std::uint64_t(0), again.tet_count));
        }
    }
}

TEST_CASE(
    "import: the .vtu and legacy .vtk files meshio and VTK write (base64, appended, zlib, binary, ASCII) give the same "
    "tagged mesh",
    "[stream][tags][fields][import]") {
    const auto dir = test::work_dir("vtu_encodings");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    const std::string msh = test::gmsh_ball(dir, "-format msh41");
    REQUIRE(python_script("linear_field_vtu.py", msh + " " + (dir / "ascii.vtu").string()).status == 0);
    // meshio's writer (inline base64, zlib by default) and VTK's (appended
    // base64 and zlib by default), and their other settings.
    const test::Run w =
        test::run("cd " + dir.string() +
                  " && /usr/bin/python3 -c \"import meshio, vtk\n"
                  "m = meshio.read('ascii.vtu')\n"
                  "meshio.write('meshio_zlib.vtu', m)\n"
                  "meshio.write('meshio_base64.vtu', m, compression=None)\n"
                  "r = vtk.vtkXMLUnstructuredGridReader(); r.SetFileName('ascii.vtu'); r.Update()\n"
                  "def write(name, setup):\n"
                  "    w = vtk.vtkXMLUnstructuredGridWriter(); w.SetInputData(r.GetOutput()); w.SetFileName(name)\n"
                  "    setup(w); assert w.Write() == 1\n"
                  "write('vtk_default.vtu', lambda w: None)\n"
                  "write('vtk_raw_zlib.vtu', lambda w: w.SetEncodeAppendedData(0))\n"
                  "write('vtk_inline64.vtu', lambda w: (w.SetDataModeToBinary(), w.SetHeaderTypeToUInt64()))\n"
                  "write('vtk_raw.vtu', lambda w: (w.SetEncodeAppendedData(0), w.SetCompressorTypeToNone()))\n"
                  "meshio.write('meshio_binary.vtk', m)\n"
                  "meshio.write('meshio_ascii.vtk', m, binary=False)\n"
                  "def legacy(name, setup):\n"
                  "    w = vtk.vtkUnstructuredGridWriter(); w.SetInputData(r.GetOutput()); w.SetFileName(name)\n"
                  "    setup(w); assert w.Write() == 1\n"
                  "legacy('vtk51_binary.vtk', lambda w: w.SetFileTypeToBinary())\n"
                  "legacy('vtk42_binary.vtk', lambda w: (w.SetFileVersion(42), w.SetFileTypeToBinary()))\n"
                  "legacy('vtk51_ascii.vtk', lambda w: None)\n"
                  "legacy('vtk42_ascii.vtk', lambda w: w.SetFileVersion(42))\n"
                  "t = open('vtk_default.vtu', 'rb').read(); i = t.find(b'<AppendedData')\n"
                  "print(t[:160], t[i:i + 40])\n\"");
    INFO(w.output);
    REQUIRE(w.status == 0);
    CHECK_THAT(w.output, Catch::Contains("vtkZLibDataCompressor") && Catch::Contains("base64"));
    REQUIRE(test::run(cli + " import ascii.vtu -o ascii.tets --quiet").status == 0);
    const std::string reference = test::content_digest((dir / "ascii.tets").string());
    // And legacy .vtk, binary (big-endian) and meshio's ASCII (17 digits).
    for (const std::string name :
         {"meshio_zlib.vtu", "meshio_base64.vtu", "vtk_default.vtu", "vtk_raw_zlib.vtu", "vtk_inline64.vtu",
          "vtk_raw.vtu", "meshio_binary.vtk", "meshio_ascii.vtk", "vtk51_binary.vtk", "vtk42_binary.vtk"}) {
        INFO(name);
        const test::Run r = test::run(cli + " import " + name + " -o " + name + ".tets --quiet");
        INFO(r.output);
        REQUIRE(r.status == 0);
        CHECK_THAT(r.output, Catch::Contains("2 regions") && Catch::Contains("point data: v.x, v.y, v.z") &&
                                 Catch::Contains("cell data: density, w.x, w.y, w.z"));
        // The same tetrahedra, elements, regions, faces, positions and
        // field values, bit for bit.
        CHECK(test::content_digest((dir / (name + ".tets")).string()) == reference);
    }
    // VTK's ASCII legacy writer prints 11 digits: the same mesh and tags,
    // positions to 1e-10.
    for (const std::string name : {"vtk51_ascii.vtk", "vtk42_ascii.vtk"}) {
        INFO(name);
        const test::Run r = test::run(cli + " import " + name + " -o " + name + ".tets");
        INFO(r.output);
        REQUIRE(r.status == 0);
        CHECK_THAT(r.output, Catch::Contains("1443 tetrahedra, 418 vertices") &&
                                 Catch::Contains("2 regions, 4 boundaries; 464 tagged triangles"));
    }
    {  // a legacy file cut short names the file, the byte and the array
        std::string text;
        {
            std::ifstream in(dir / "vtk51_binary.vtk", std::ios::binary);
            text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
        }
        std::ofstream(dir / "short.vtk", std::ios::binary) << text.substr(0, text.find("CONNECTIVITY") + 100);
        const test::Run bad = test::run(cli + " import short.vtk -o short.tets --quiet");
        CHECK(bad.status != 0);
        CHECK_THAT(bad.output, Catch::Contains("short.vtk: byte ") && Catch::Contains("CONNECTIVITY: the file ends"));
        CHECK_FALSE(fs::exists(dir / "short.tets"));
    }
    SECTION("a damaged compressed block and LZ4 are refused by name") {
        std::string text;
        {
            std::ifstream in(dir / "vtk_raw_zlib.vtu", std::ios::binary);
            text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
        }
        std::string damaged = text;
        damaged[damaged.size() - 200] ^= 0x5A;  // inside the last array's compressed blocks
        std::ofstream(dir / "damaged.vtu", std::ios::binary) << damaged;
        const test::Run bad = test::run(cli + " import damaged.vtu -o damaged.tets --quiet");
        CHECK(bad.status != 0);
        CHECK_THAT(bad.output, Catch::Contains("damaged.vtu") && Catch::Contains("DataArray"));
        CHECK_FALSE(fs::exists(dir / "damaged.tets"));
        std::string lz4 = text;
        lz4.replace(lz4.find("vtkZLibDataCompressor"), 21, "vtkLZ4DataCompressor ");
        std::ofstream(dir / "lz4.vtu", std::ios::binary) << lz4;
        const test::Run refused = test::run(cli + " import lz4.vtu -o lz4.tets --quiet");
        CHECK(refused.status != 0);
        CHECK_THAT(refused.output, Catch::Contains("vtkLZ4DataCompressor") && Catch::Contains("not supported"));
    }
}

TEST_CASE("tags: node and element numbers beyond 2^32 come through import, refinement and export exactly",
          "[stream][tags][import][export]") {
    // 64-bit numbers without 2^32 of anything: Gmsh's tags are size_t and
    // may be sparse, so two tetrahedra can have element numbers past 2^34
    // and node tags past 2^32.
    const auto dir = test::work_dir("tags_64bit");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    const std::uint64_t node0 = (std::uint64_t(1) << 32) + 1, element0 = (std::uint64_t(1) << 34) + 1;
    {
        std::ofstream msh(dir / "big_tags.msh");
        msh << "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 5 " << node0 << " " << node0 + 4 << "\n3 1 0 5\n";
        for (int i = 0; i < 5; ++i)
            msh << node0 + i << "\n";
        msh << "0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 1\n$EndNodes\n$Elements\n1 2 " << element0 << " " << element0 + 1
            << "\n3 1 4 2\n"
            << element0 << " " << node0 << " " << node0 + 1 << " " << node0 + 2 << " " << node0 + 3 << "\n"
            << element0 + 1 << " " << node0 + 1 << " " << node0 + 2 << " " << node0 + 3 << " " << node0 + 4
            << "\n$EndElements\n";
    }
    const test::Run imported = test::run(cli + " import big_tags.msh -o big.tets --quiet");
    INFO(imported.output);
    REQUIRE(imported.status == 0);
    REQUIRE(test::run(cli + " refine big.tets -o leaves.tets --max-level 3 --quiet").status == 0);
    const auto volumes = volume_by_element((dir / "leaves.tets").string());
    REQUIRE(volumes.size() == 2);
    CHECK(std::fabs(volumes.at(element0) - 1.0 / 6) < 1e-13);
    CHECK(std::fabs(volumes.at(element0 + 1) - 2.0 / 6) < 1e-13);
    // VTK reads the element array as Int64, every value exact.
    for (const std::string ext : {".vtu", ".vtkhdf"}) {
        INFO(ext);
        REQUIRE(test::run(cli + " export leaves.tets -o leaves" + ext + " --quiet").status == 0);
        const std::string reader = ext == ".vtu" ? "vtkXMLUnstructuredGridReader" : "vtkHDFReader";
        const test::Run r =
            test::run("cd " + dir.string() + " && /usr/bin/python3 -c \"import vtk\n" +
                      "from vtkmodules.util.numpy_support import vtk_to_numpy as n\n"
                      "r = vtk." +
                      reader + "(); r.SetFileName('leaves" + ext +
                      "'); r.Update(); e = r.GetOutput().GetCellData().GetArray('element')\n"
                      "print('type', e.GetDataTypeSize(), 'values', ' '.join(str(v) for v in sorted(set(n(e)))))\"");
        INFO(r.output);
        REQUIRE(r.status == 0);
        CHECK_THAT(r.output,
                   Catch::Contains("type 8 values " + std::to_string(element0) + " " + std::to_string(element0 + 1)));
    }
}

TEST_CASE("import: second-order meshes by their corners, and TetGen's .node, .ele and .face, keep the mesh and tags",
          "[stream][tags][import]") {
    const auto dir = test::work_dir("tags_other_inputs");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    const std::string first = test::gmsh_ball(dir, "-format msh41");
    const Measures input = measures(first);
    const auto digest_of = [&](const std::string& in) {
        const test::Run r = test::run(cli + " import " + in + " -o " + in + ".tets --quiet");
        INFO(r.output);
        REQUIRE(r.status == 0);
        return std::pair{test::content_digest((dir / (in + ".tets")).string()), r.output};
    };
    {  // gmsh's second-order mesh (tetrahedron10, triangle6) is its first-order mesh and a note
        const std::string second = test::gmsh_ball(dir, "-format msh41 -order 2");
        const auto [a, note] = digest_of(fs::path(second).filename().string());
        CHECK(a == digest_of(fs::path(first).filename().string()).first);
        CHECK_THAT(note, Catch::Contains(std::to_string(input.tetrahedra + input.triangles) +
                                         " higher-order cells taken by their corners") &&
                             Catch::Contains("gmsh type 11 (tetrahedron10): " + std::to_string(input.tetrahedra)));
        // The same through meshio's .vtu (VTK_QUADRATIC_TETRA, VTK_QUADRATIC_TRIANGLE).
        const test::Run w = test::run("cd " + dir.string() +
                                      " && /usr/bin/python3 -c \"import meshio\n"
                                      "for name, source in (('o1', '" +
                                      first + "'), ('o2', '" + second +
                                      "')):\n"
                                      "    m = meshio.read(source); m.point_data = {}; m.cell_sets = {}\n"
                                      "    meshio.write(name + '.vtu', m)\n\" 2>&1");
        INFO(w.output);
        REQUIRE(w.status == 0);
        const auto [b, vtu_note] = digest_of("o2.vtu");
        CHECK(b == digest_of("o1.vtu").first);
        CHECK_THAT(vtu_note,
                   Catch::Contains("VTK cell type 24 (quadratic tetra): " + std::to_string(input.tetrahedra)));
    }
    {  // TetGen: regions from the element attribute, boundaries from .face markers, a point attribute
        REQUIRE(python_script("tetgen_files.py", first + " " + (dir / "tg").string()).status == 0);
        const test::Run r = test::run(cli + " import tg.ele -o tg.tets");
        INFO(r.output);
        REQUIRE(r.status == 0);
        CHECK_THAT(r.output, Catch::Contains("2 regions, 4 boundaries; " + std::to_string(input.triangles) +
                                             " tagged triangles") &&
                                 Catch::Contains("point data: attribute0"));
        REQUIRE(test::run(cli + " export tg.tets -o tg.msh --quiet").status == 0);
        require_same_measures(input, measures((dir / "tg.msh").string()));
        CHECK(digest_of("tg.node").first == test::content_digest((dir / "tg.tets").string()));
        TetsReader t((dir / "tg.tets").string());
        ChunkData c;
        t.read_chunk(0, c);
        for (const Vertex& v : c.vertices)
            REQUIRE(v.attributes[0] == v.position[0] + 2 * v.position[1]);  // the same double, written to 17 digits
        // A damaged .ele names its file, line and what is wrong.
        std::ofstream(dir / "bad.node") << "4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n";
        std::ofstream(dir / "bad.ele") << "# one tetrahedron\n1 4 0\n1 1 2 3 9\n";
        const test::Run bad = test::run(cli + " import bad.ele -o bad.tets");
        CHECK(bad.status != 0);
        CHECK_THAT(bad.output,
                   Catch::Contains("bad.ele: line 3: tetrahedron 1 refers to point 9, which is not defined"));
        CHECK_FALSE(fs::exists(dir / "bad.tets"));
    }
}
