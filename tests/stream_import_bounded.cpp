// The bounded-memory import (import_bounded.cpp): the in-memory import's
// bytes from a budget far below the mesh, under a memory limit the
// in-memory import cannot meet, and clear refusals.
#include <catch2/catch.hpp>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "stream_check.h"
#include "tetstream/stream/mesh_jobs.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

/// `dir`/kuhnN.msh, the unit cube in n^3 Kuhn cells, binary MSH 4.1 with two
/// tagged volumes and a tagged face, and with `data` point and element data
/// (tests/kuhn_msh.py).
std::string kuhn_msh(const fs::path& dir, int n, bool data = false) {
    const std::string out = (dir / ("kuhn" + std::to_string(n) + (data ? "_data" : "") + ".msh")).string();
    const test::Run r = test::run("/usr/bin/python3 " + std::string(TETSTREAM_SOURCE_DIR) + "/tests/kuhn_msh.py " +
                                  std::to_string(n) + " " + out + (data ? " --data" : ""));
    REQUIRE(r.status == 0);
    return out;
}

ImportReport import_to(const std::string& in, const std::string& out, std::uint64_t memory_bytes) {
    ImportOptions o;
    o.input = in;
    o.output = out;
    o.generator = "tetstream test";  // the same header for both imports
    o.chunk_tets = 500;
    o.memory_bytes = memory_bytes;
    return import_mesh(o);
}

}  // namespace

/// `vtu` as VTK 9's XML writer and meshio write it, in `dir`: raw appended
/// data, uncompressed with UInt32 headers and in zlib blocks of 4096 bytes;
/// VTK's default (appended base64, zlib); inline base64, uncompressed;
/// meshio's default (inline base64, zlib). In that order.
std::vector<std::string> vtu_rewrites(const fs::path& dir, const std::string& vtu) {
    const test::Run r =
        test::run("cd " + dir.string() +
                  " && /usr/bin/python3 -c \"import meshio, vtk\n"
                  "r = vtk.vtkXMLUnstructuredGridReader(); r.SetFileName('" +
                  vtu +
                  "'); r.Update()\n"
                  "def write(name, setup):\n"
                  "    w = vtk.vtkXMLUnstructuredGridWriter(); w.SetInputData(r.GetOutput()); w.SetFileName(name)\n"
                  "    setup(w); assert w.Write() == 1\n"
                  "write('vtk_raw.vtu', lambda w: (w.SetEncodeAppendedData(0), w.SetCompressorTypeToNone(), "
                  "w.SetHeaderTypeToUInt32()))\n"
                  "write('vtk_zlib.vtu', lambda w: (w.SetEncodeAppendedData(0), w.SetBlockSize(4096)))\n"
                  "write('vtk_default.vtu', lambda w: w.SetBlockSize(4096))\n"
                  "write('vtk_inline.vtu', lambda w: (w.SetDataModeToBinary(), w.SetCompressorTypeToNone()))\n"
                  "meshio.write('meshio.vtu', meshio.read('" +
                  vtu + "'))\n\"");
    INFO(r.output);
    REQUIRE(r.status == 0);
    std::vector<std::string> files;
    for (const char* name : {"vtk_raw", "vtk_zlib", "vtk_default", "vtk_inline", "meshio"})
        files.push_back((dir / (std::string(name) + ".vtu")).string());
    return files;
}

TEST_CASE("import_bounded: in a 1 MiB bound, a mesh gives the in-memory import's bytes and report",
          "[stream][import][import_bounded]") {
    const fs::path dir = test::work_dir("import_bounded_bytes");
    // Gmsh's box with a ball (tags on two volumes and four surfaces, one
    // between the volumes), first and second order; the Kuhn cube (half its
    // tetrahedra negatively oriented, its nodes in one block), with point
    // data (levels, a scalar and a vector field, a second time step) and
    // element data; a refinement of the plain cube exported by tetstream
    // (its levels and input elements as point and element data).
    const std::string cube = kuhn_msh(dir, 12, true), exported = (dir / "exported.msh").string();
    const std::string in = "cd " + dir.string() + " && " + test::cli();
    REQUIRE(test::run(in + " import " + kuhn_msh(dir, 8) + " -o cube.tets --quiet").status == 0);
    REQUIRE(test::run(in + " refine cube.tets -o leaves.tets --max-level 1 --quiet").status == 0);
    REQUIRE(test::run(in + " export leaves.tets -o " + exported + " --quiet").status == 0);
    // And .vtu: tetstream's export of the refined cube (levels, regions,
    // input elements, tagged triangles) and of the cube with its fields;
    // the ball with a vector field and Gmsh's regions, as VTK's and meshio's
    // writers put it: raw and base64, appended and inline, zlib or not.
    REQUIRE(test::run(in + " export leaves.tets -o leaves.vtu --quiet").status == 0);
    REQUIRE(test::run(in + " import " + cube + " -o fields.tets --quiet").status == 0);
    REQUIRE(test::run(in + " export fields.tets -o fields.vtu --quiet").status == 0);
    // The cube with entities that cannot be Gmsh's, which export writes as
    // $ElementData 'gmsh:geometrical', to be read in their place.
    test::rewrite_chunks((dir / "fields.tets").string(), (dir / "odd.tets").string(), [](std::uint64_t, ChunkData& c) {
        for (OriginTags& o : c.origins)
            o.cells[0] = 0.5 + double(o.element % 3);
    });
    REQUIRE(test::run(in + " export odd.tets -o odd.msh --quiet").status == 0);
    REQUIRE(test::run("/usr/bin/python3 " + std::string(TETSTREAM_SOURCE_DIR) + "/tests/linear_field_vtu.py " +
                      test::gmsh_ball(dir, "-format msh41") + " " + (dir / "ball.vtu").string())
                .status == 0);
    std::vector<std::string> meshes = {test::gmsh_ball(dir, "-format msh41 -bin"),
                                       test::gmsh_ball(dir, "-format msh41 -bin -order 2"),
                                       kuhn_msh(dir, 30),
                                       cube,
                                       exported,
                                       (dir / "leaves.vtu").string(),
                                       (dir / "fields.vtu").string(),
                                       (dir / "odd.msh").string()};
    for (const std::string& vtu : vtu_rewrites(dir, "ball.vtu"))
        meshes.push_back(vtu);
    std::size_t cell_data_seen = 0;
    bool odd_entities = false;
    for (const std::string& msh : meshes) {
        INFO(msh);
        const ImportReport memory = import_to(msh, (dir / "memory.tets").string(), 0);
        const ImportReport bounded = import_to(msh, (dir / "bounded.tets").string(), 1 << 20);
        CHECK(test::file_bytes(dir / "bounded.tets") == test::file_bytes(dir / "memory.tets"));
        CHECK(bounded.tetrahedra == memory.tetrahedra);
        CHECK(bounded.nodes == memory.nodes);
        CHECK(bounded.vertices == memory.vertices);
        CHECK(bounded.reoriented == memory.reoriented);
        CHECK(bounded.regions == memory.regions);
        CHECK(bounded.boundaries == memory.boundaries);
        CHECK(bounded.boundary_triangles == memory.boundary_triangles);
        CHECK(bounded.unmatched_triangles == memory.unmatched_triangles);
        CHECK(bounded.duplicate_triangles == memory.duplicate_triangles);
        CHECK(bounded.high_order_cells == memory.high_order_cells);
        CHECK(bounded.high_order_kinds == memory.high_order_kinds);
        CHECK(bounded.other_cells == memory.other_cells);
        CHECK(bounded.other_cell_kinds == memory.other_cell_kinds);
        CHECK(bounded.fields == memory.fields);
        CHECK(bounded.dropped_fields == memory.dropped_fields);
        CHECK(bounded.cell_values == memory.cell_values);
        CHECK(bounded.dropped_cell_data == memory.dropped_cell_data);
        CHECK(bounded.levels == memory.levels);
        CHECK(memory.boundary_triangles > 0);
        cell_data_seen += !memory.cell_values.empty();
        if (msh.ends_with("odd.msh"))  // its entities from the section, not from the blocks
            odd_entities = test::value_by_element((dir / "bounded.tets").string(), 0) ==
                           test::value_by_element((dir / "odd.tets").string(), 0);
        // The scratch files were unlinked when made.
        CHECK(test::files_named(dir, "scratch") == 0);
    }
    // Cell values from $ElementData (the cube's) and from cell arrays (the
    // ball's: gmsh:geometrical and linear_field_vtu.py's, each rewrite).
    CHECK(cell_data_seen >= 6);
    CHECK(odd_entities);
}

// ASan and TSan reserve terabytes of address space: no `ulimit -v` for a
// sanitized program (tests/CMakeLists.txt: this file may not be itself).
#if !defined(TETSTREAM_SANITIZED)
TEST_CASE(
    "import_bounded: under a 256 MB memory limit the in-memory import cannot meet, the bounded one writes its file "
    "(.msh and .vtu)",
    "[stream][import][import_bounded]") {
    const fs::path dir = test::work_dir("import_bounded_limit");
    // 2,058,000 tetrahedra, 94 MB of file: the in-memory import needs about
    // 370 MB of address space, the bounded one about 150 in 32 MiB.
    const std::string msh = kuhn_msh(dir, 70);
    const std::string limited = "ulimit -v 256000 && ";
    const std::string unlimited = (dir / "unlimited.tets").string(), bounded = (dir / "bounded.tets").string(),
                      refused = (dir / "refused.tets").string();
    REQUIRE(test::run(test::cli() + " import " + msh + " -o " + unlimited + " --quiet").status == 0);
    const test::Run memory = test::run(limited + test::cli() + " import " + msh + " -o " + refused + " --quiet");
    CHECK(memory.status != 0);
    CHECK_THAT(memory.output, Catch::Contains("out of memory") && Catch::Contains("--memory-mib"));
    CHECK_FALSE(fs::exists(refused));
    const test::Run run =
        test::run(limited + test::cli() + " import " + msh + " -o " + bounded + " --memory-mib 32 --quiet");
    REQUIRE(run.status == 0);
    CHECK(test::content_digest(bounded) == test::content_digest(unlimited));
    // The same mesh as tetstream's .vtu (118 MB): in memory it needs about
    // 1 GB, in 32 MiB about 80 MB.
    const std::string vtu = (dir / "cube.vtu").string(), from_vtu = (dir / "from_vtu.tets").string();
    REQUIRE(test::run(test::cli() + " export " + unlimited + " -o " + vtu + " --quiet").status == 0);
    REQUIRE(test::run(test::cli() + " import " + vtu + " -o " + from_vtu + " --quiet").status == 0);
    const test::Run vtu_memory = test::run(limited + test::cli() + " import " + vtu + " -o " + refused + " --quiet");
    CHECK(vtu_memory.status != 0);
    CHECK_THAT(vtu_memory.output, Catch::Contains("out of memory"));
    CHECK_FALSE(fs::exists(refused));
    const test::Run vtu_bounded =
        test::run(limited + test::cli() + " import " + vtu + " -o " + bounded + " --memory-mib 32 --quiet");
    REQUIRE(vtu_bounded.status == 0);
    CHECK(test::content_digest(bounded) == test::content_digest(from_vtu));
    CHECK(test::files_named(dir, "scratch") == 0);
}
#endif

TEST_CASE("import_bounded: what it does not read is refused by name, and damage by its byte",
          "[stream][import][import_bounded]") {
    const fs::path dir = test::work_dir("import_bounded_refusals");
    const std::string out = (dir / "out.tets").string();
    auto refusal = [&](const std::string& in) {
        try {
            import_to(in, out, 1 << 20);
        } catch (const Error& e) {
            CHECK_FALSE(fs::exists(out));
            return std::string(e.what());
        }
        FAIL("no refusal");
        return std::string();
    };
    // ASCII MSH 4.1 and MSH 2.2: the format named.
    const std::string ascii =
        test::write_file(dir / "ascii.msh",
                         "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 4 1 4\n3 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n"
                         "0 1 0\n0 0 1\n$EndNodes\n$Elements\n1 1 1 1\n3 1 4 1\n1 1 2 3 4\n$EndElements\n");
    CHECK_THAT(refusal(ascii),
               Catch::Contains("ascii.msh") && Catch::Contains("'4.1 0 8'") && Catch::Contains("binary MSH 4.1"));
    // Another format.
    CHECK_THAT(refusal(test::write_file(dir / "x.vtk", "# vtk DataFile Version 2.0\n")),
               Catch::Contains("x.vtk") && Catch::Contains("binary Gmsh MSH 4.1") && Catch::Contains(".vtu"));
    // A budget below 1 MiB.
    CHECK_THROWS_WITH(import_to(kuhn_msh(dir, 2), out, 1000), Catch::Contains("at least 1 MiB"));

    const std::string good = test::file_bytes(kuhn_msh(dir, 2));
    // Cut inside the elements: the block that does not fit, before a byte
    // of it is read; cut inside the section names: where the file ends.
    CHECK_THAT(refusal(test::write_file(dir / "short.msh", good.substr(0, good.size() - 40))),
               Catch::Contains("short.msh: byte ") && Catch::Contains("an element block of 24 exceeds the file"));
    CHECK_THAT(refusal(test::write_file(dir / "shorter.msh", good.substr(0, good.find("$Nodes") + 20))),
               Catch::Contains("shorter.msh: byte ") && Catch::Contains("the file ends reading the node count"));
    // Node tags with a gap: the tags named.
    std::string gap = good;
    const std::size_t nodes = gap.find("$Nodes\n") + 7;
    std::uint64_t max_tag;
    std::memcpy(&max_tag, gap.data() + nodes + 24, 8);
    ++max_tag;
    std::memcpy(gap.data() + nodes + 24, &max_tag, 8);
    CHECK_THAT(refusal(test::write_file(dir / "gap.msh", gap)), Catch::Contains("gap.msh: byte ") &&
                                                                    Catch::Contains("node tags 1 to 28 for 27 nodes") &&
                                                                    Catch::Contains("consecutive"));
    // An element naming a node past the last: the element and the node.
    std::string bad = good;
    const std::uint64_t missing = 99;
    std::memcpy(bad.data() + bad.size() - std::string("\n$EndElements\n").size() - 8, &missing, 8);
    CHECK_THAT(refusal(test::write_file(dir / "bad.msh", bad)),
               Catch::Contains("bad.msh: byte ") && Catch::Contains("refers to node 99, which is not defined"));
    // Point data for a node that is not there; element data before the
    // elements.
    std::string data = good + "$NodeData\n1\n\"f\"\n1\n0.0\n3\n0\n1\n1\n";
    const std::int32_t node = 28;
    const double value = 1.5;
    data.append(reinterpret_cast<const char*>(&node), 4).append(reinterpret_cast<const char*>(&value), 8);
    data += "\n$EndNodeData\n";
    CHECK_THAT(refusal(test::write_file(dir / "data.msh", data)),
               Catch::Contains("data.msh: byte ") &&
                   Catch::Contains("$NodeData 'f' gives a value for node 28, which is not defined"));
    // Element data is carried as cell values, after each tetrahedron's
    // entity, and what import does not carry (two components) is named,
    // by both imports alike.
    std::string pressure = good + "$ElementData\n1\n\"pressure\"\n1\n0.0\n3\n0\n1\n1\n";
    const std::int32_t element = 9;  // the first tetrahedron (tests/kuhn_msh.py: 8 triangles first)
    pressure.append(reinterpret_cast<const char*>(&element), 4).append(reinterpret_cast<const char*>(&value), 8);
    pressure += "\n$EndElementData\n$ElementData\n1\n\"uv\"\n1\n0.0\n3\n0\n2\n1\n";
    pressure.append(reinterpret_cast<const char*>(&element), 4).append(reinterpret_cast<const char*>(&value), 8);
    pressure.append(reinterpret_cast<const char*>(&value), 8) += "\n$EndElementData\n";
    const std::string with_pressure = test::write_file(dir / "pressure.msh", pressure);
    for (const std::uint64_t memory : {std::uint64_t(1) << 20, std::uint64_t(0)}) {
        INFO("memory " << memory);
        const ImportReport r = import_to(with_pressure, out, memory);
        CHECK(r.cell_values == std::vector<std::string>{kGmshEntityCellValue, "pressure"});
        CHECK(r.dropped_cell_data == std::vector<std::string>{"uv"});
        // Element 9 has 1.5, the others 0; each is in entity 1 or 2.
        TetsReader t(out);
        CHECK(t.header().cell_names == r.cell_values);
        ChunkData c;
        std::uint64_t ones = 0, zeros = 0;
        for (std::uint64_t k = 0; k < t.chunk_count(); ++k) {
            t.read_chunk(k, c);
            for (const OriginTags& o : c.origins) {
                ones += o.element == 9 && o.cells[1] == 1.5;
                zeros += o.element != 9 && o.cells[1] == 0;
                CHECK(o.cells[0] == o.region);  // tests/kuhn_msh.py: entity 1 in physical 1, 2 in 2
            }
        }
        CHECK(ones == 1);
        CHECK(ones + zeros == t.summary().tet_count);
    }
    fs::remove(out);
    std::string early = good;
    early.insert(early.find("$Elements"), "$ElementData\n1\n\"element\"\n1\n0.0\n3\n0\n1\n0\n\n$EndElementData\n");
    CHECK_THAT(refusal(test::write_file(dir / "early.msh", early)),
               Catch::Contains("early.msh: byte ") && Catch::Contains("$ElementData before $Elements"));
}

TEST_CASE("import_bounded: a .vtu it does not read is refused by name, and damage by its byte",
          "[stream][import][import_bounded]") {
    const fs::path dir = test::work_dir("import_bounded_vtu_refusals");
    const std::string out = (dir / "out.tets").string();
    auto refusal = [&](const std::string& name, const std::string& bytes) {
        try {
            import_to(test::write_file(dir / name, bytes), out, 1 << 20);
        } catch (const Error& e) {
            CHECK_FALSE(fs::exists(out));
            return std::string(e.what());
        }
        FAIL("no refusal");
        return std::string();
    };
    const std::string in = "cd " + dir.string() + " && " + test::cli();
    REQUIRE(test::run(in + " import " + kuhn_msh(dir, 4) + " -o cube.tets --quiet").status == 0);
    REQUIRE(test::run(in + " export cube.tets -o cube.vtu --quiet").status == 0);
    const std::string good = test::file_bytes(dir / "cube.vtu");
    const std::vector<std::string> rewrites = vtu_rewrites(dir, "cube.vtu");
    const std::string zlib = test::file_bytes(rewrites[1]), inline64 = test::file_bytes(rewrites[3]);
    // What it does not read: ASCII arrays, an unknown encoding, LZ4; and
    // appended arrays without their data.
    CHECK_THAT(refusal("cut.vtu", good.substr(0, good.find("<AppendedData"))),
               Catch::Contains("cut.vtu: byte ") && Catch::Contains("the file has no <AppendedData>"));
    std::string hex = good;
    hex.replace(hex.find("encoding=\"raw\""), 14, "encoding=\"hex\"");
    CHECK_THAT(refusal("hex.vtu", hex),
               Catch::Contains("hex.vtu: byte ") && Catch::Contains("encoding 'hex' is not supported"));
    std::string lz4 = zlib;
    lz4.replace(lz4.find("vtkZLibDataCompressor"), 21, "vtkLZ4DataCompressor ");
    CHECK_THAT(refusal("lz4.vtu", lz4), Catch::Contains("lz4.vtu: byte ") && Catch::Contains("vtkLZ4DataCompressor") &&
                                            Catch::Contains("not supported"));
    std::string mixed = good;
    mixed.replace(mixed.find("format=\"appended\""), 17, "format=\"ascii\"   ");
    CHECK_THAT(refusal("mixed.vtu", mixed),  // an ASCII array
               Catch::Contains("mixed.vtu: byte ") && Catch::Contains("is format=\"ascii\""));
    // Cut inside the last array (uncompressed: its byte count exceeds the
    // file; compressed: a block runs past its end); a byte count that is not the array's; a
    // damaged zlib block; a node past the last.
    CHECK_THAT(refusal("short.vtu", good.substr(0, good.size() - 300)),
               Catch::Contains("short.vtu: byte ") && Catch::Contains("DataArray gmsh:geometrical of") &&
                   Catch::Contains("bytes exceeds the file"));
    CHECK_THAT(refusal("short_zlib.vtu", zlib.substr(0, zlib.size() - 40)),
               Catch::Contains("short_zlib.vtu: byte ") && Catch::Contains("the file ends inside DataArray"));
    std::string size = good;
    const std::size_t base = size.find('_', size.find("<AppendedData")) + 1;
    size[base] ^= 8;  // the first array's byte count
    CHECK_THAT(refusal("size.vtu", size),
               Catch::Contains("size.vtu: byte " + std::to_string(base)) && Catch::Contains("has the wrong size"));
    std::string damaged = zlib;
    damaged[damaged.size() - 200] ^= 0x5A;
    CHECK_THAT(refusal("damaged.vtu", damaged),
               Catch::Contains("damaged.vtu: byte ") && Catch::Contains("is damaged (zlib)"));
    std::string bad64 = inline64;
    const std::size_t text = bad64.find('>', bad64.find("<DataArray")) + 1;
    bad64[bad64.find_first_not_of(" \n", text) + 5] = '*';
    CHECK_THAT(refusal("bad64.vtu", bad64),
               Catch::Contains("bad64.vtu: byte ") && Catch::Contains("'*' where base64 was expected"));
    std::string node = good;
    const std::size_t connectivity =
        std::stoull(node.substr(node.find("offset=\"", node.find("Name=\"connectivity\"")) + 8));
    const std::int64_t past = 1 << 20;
    std::memcpy(node.data() + base + connectivity + 8, &past, 8);
    CHECK_THAT(refusal("node.vtu", node),
               Catch::Contains("node.vtu: byte " + std::to_string(base + connectivity + 8)) &&
                   Catch::Contains("DataArray connectivity value 0 is not a whole number"));
    // A region past 2^31 - 1 is refused on a tetrahedron, not on a cell
    // import does not keep (meshio's .vtu: inline base64, zlib); a cell
    // array import does not carry is named, by both imports.
    const test::Run w =
        test::run("cd " + dir.string() +
                  " && /usr/bin/python3 -c \"import meshio\n"
                  "p = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]\n"
                  "for name, r in (('line', [1, 5000000000]), ('tet', [5000000000, 1])):\n"
                  "    meshio.write(name + '.vtu', meshio.Mesh(p, [('tetra', [[0, 1, 2, 3]]), "
                  "('line', [[0, 1]])], cell_data={'region': [[r[0]], [r[1]]], 'density': [[0.5], [0.25]], "
                  "'uv': [[[1, 2]], [[3, 4]]]}))\n\"");
    INFO(w.output);
    REQUIRE(w.status == 0);
    const ImportReport line = import_to((dir / "line.vtu").string(), out, 1 << 20);
    CHECK(line.tetrahedra == 1);
    CHECK(line.other_cells == 1);
    CHECK(line.cell_values == std::vector<std::string>{"density"});
    CHECK(line.dropped_cell_data == std::vector<std::string>{"uv"});
    const std::string bounded = test::content_digest(out);
    const ImportReport in_memory = import_to((dir / "line.vtu").string(), out, 0);
    CHECK(in_memory.cell_values == line.cell_values);
    CHECK(in_memory.dropped_cell_data == line.dropped_cell_data);
    CHECK(test::content_digest(out) == bounded);
    const test::Run note = test::run(in + " import line.vtu -o line.tets --memory-mib 1");
    CHECK(note.status == 0);
    CHECK_THAT(note.output,
               Catch::Contains("cell data: density") && Catch::Contains("line.vtu: cell data 'uv' is not carried"));
    fs::remove(out);
    CHECK_THAT(refusal("tet.vtu", test::file_bytes(dir / "tet.vtu")),
               Catch::Contains("tet.vtu: byte ") && Catch::Contains("region 5000000000 is above 2^31 - 1"));
    CHECK(test::files_named(dir, "scratch") == 0);
}
