// Tests of the command-line program's guards (stream/cli/ and the
// jobs it runs): what cannot work is refused before it allocates, with a
// message that says why, and what is capped says so.
#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <catch2/catch.hpp>
#include <filesystem>

#include "stream_check.h"

using namespace tetstream;
namespace fs = std::filesystem;

TEST_CASE("cli: grids that cannot fit or hold no surface are refused before OpenVDB allocates them",
          "[stream][cli][reliability]") {
    const auto dir = test::work_dir("cli_grid_guards");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    const struct {
        std::string arguments, message;
    } cases[] = {
        {"sphere --half-width 1000", "more than half this machine's"},
        {"sphere --voxel 1e-7", "more than half this machine's"},
        {"sphere --radius 1e30 --voxel 0.0025", "more than half this machine's"},
        {"sphere --radius nan", "is not a finite number"},
        {"sphere --voxel 1e30", "smaller than two voxels"},
        {"sphere --center 0.5 nan 0.5", "--center must be finite"},
        {"box --half-width 1000", "more than half this machine's"},
        {"box --min 0 0 0 --max 1 0 1", "--max must exceed --min"},
        {"sphere --radius 1e-9 --voxel 0.0025", "smaller than two voxels"},
        {"platonic --scale 1e20 --voxel 0.005", "more than half this machine's"},
    };
    for (const auto& c : cases) {
        INFO(c.arguments);
        const test::Run r = test::run(cli + " grid " + c.arguments + " -o g.vdb");
        CHECK(r.status != 0);
        CHECK_THAT(r.output, Catch::Contains(c.message));
        CHECK(fs::is_empty(dir));
    }
}

TEST_CASE("cli: refine runs on the threads there are and refuses buffers larger than the machine",
          "[stream][cli][reliability]") {
    const auto dir = test::work_dir("cli_refine_guards");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    REQUIRE(test::run(cli + " gen box --cells 2 -o box.tets").status == 0);
    const test::Run many = test::run(cli + " refine box.tets -o a.tets --min-length 0.2 --threads 10000 --quiet");
    CHECK(many.status == 0);
    CHECK_THAT(many.output, Catch::Contains("10000 threads requested; this machine runs"));
    const test::Run pieces =
        test::run(cli + " refine box.tets -o b.tets --piece-mib 4096 --tokens-per-thread 64 --quiet");
    CHECK(pieces.status != 0);
    CHECK_THAT(pieces.output, Catch::Contains("of buffers, more than half this machine's"));
    CHECK_FALSE(fs::exists(dir / "b.tets"));
}

TEST_CASE("cli: a number option refuses what is not a finite number in range, in the user's words",
          "[stream][cli][reliability]") {
    const auto dir = test::work_dir("cli_numbers");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    REQUIRE(test::run(cli + " gen box --cells 1 -o box.tets").status == 0);
    for (const std::string value : {"-1", "nan", "inf", "1e400", "0.1x", "''"}) {
        INFO(value);
        const test::Run r = test::run(cli + " refine box.tets -o x.tets --min-length " + value);
        CHECK(r.status != 0);
        CHECK_THAT(r.output, Catch::Contains("--min-length"));
        CHECK(r.output.size() < 400);  // no 309-digit bound
        CHECK_FALSE(fs::exists(dir / "x.tets"));
    }
    const test::Run zero = test::run(cli + " grid sphere --voxel 0 -o g.vdb");
    CHECK(zero.status != 0);
    CHECK_THAT(zero.output, Catch::Contains("must be above 0"));
}

TEST_CASE("cli: a refinement that splits nothing says so", "[stream][cli][reliability]") {
    const auto dir = test::work_dir("cli_nothing_split");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    REQUIRE(test::run(cli + " gen box --cells 2 -o box.tets").status == 0);
    // A sphere far from the mesh: nothing to refine.
    const test::Run far = test::run(cli + " refine box.tets -o a.tets --sphere-center 50 50 50 --quiet");
    CHECK(far.status == 0);
    CHECK_THAT(far.output, Catch::Contains("warning: no edge was split"));
    const test::Run near = test::run(cli + " refine box.tets -o b.tets --min-length 0.2 --quiet");
    CHECK(near.status == 0);
    CHECK_THAT(near.output, !Catch::Contains("warning"));
}

TEST_CASE("cli: grid names are checked where they are made and escaped or refused where they are read",
          "[stream][cli][reliability]") {
    const auto dir = test::work_dir("cli_names");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    for (const char* name : {"'p\"h<&>i'", "level", "a:b", "''", "abcdefghijklmnopqrstuvwxyz01"}) {
        INFO(name);
        const test::Run r = test::run(cli + " grid sphere --voxel 0.02 --name " + name + " -o g.vdb");
        CHECK(r.status != 0);
        CHECK_THAT(r.output, Catch::Contains("--name"));
        CHECK_FALSE(fs::exists(dir / "g.vdb"));
    }
    // A user's own .vdb may name its grids anything: the names reach the
    // leaves' attributes, and an export escapes them for XML.
    openvdb::initialize();
    auto write_grid = [&](const std::string& file, const std::string& name) {
        auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(0.3f, openvdb::Vec3f(0.5f), 0.02f);
        g->setName(name);
        openvdb::io::File(dir / file).write({g});
    };
    write_grid("odd.vdb", "p\"h<&>i");
    write_grid("level.vdb", "level");
    write_grid("long.vdb", "a_grid_name_of_thirty_two_bytes_");
    REQUIRE(test::run(cli + " gen box --cells 2 -o box.tets").status == 0);
    test::Run r = test::run(cli + " refine box.tets -o x.tets --grid odd.vdb --split surface --quiet");
    INFO(r.output);
    REQUIRE(r.status == 0);
    REQUIRE(test::run(cli + " export x.tets -o x.vtu --quiet").status == 0);
    r = test::run("/usr/bin/python3 -c \"import meshio; print(sorted(meshio.read('" + (dir / "x.vtu").string() +
                  "').point_data))\"");
    CHECK_THAT(r.output, Catch::Contains("'level', 'p\"h<&>i'"));
    for (const auto& [file, message] : {std::pair{"level.vdb", "a grid named 'level'"},
                                        std::pair{"long.vdb", "makes an attribute name of 32 bytes"}}) {
        r = test::run(cli + " refine box.tets -o y.tets --grid " + file + " --split surface --quiet");
        CHECK(r.status != 0);
        CHECK_THAT(r.output, Catch::Contains(message));
        CHECK_FALSE(fs::exists(dir / "y.tets"));
    }
}

TEST_CASE("cli: --traversal breadth-first writes the depth-first digest with grid criteria and counts fewer calls",
          "[stream][cli][breadth_first]") {
    const auto dir = test::work_dir("cli_breadth_first");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    REQUIRE(test::run(cli + " gen box --cells 4 --jitter 0.1 -o box.tets --quiet").status == 0);
    REQUIRE(test::run(cli + " grid sphere --voxel 0.01 -o s.vdb").status == 0);
    const std::string job = " refine box.tets --grid s.vdb --split surface --split error:0.002 --min-length 0.02";
    const test::Run depth = test::run(cli + job + " -o d.tets");
    INFO(depth.output);
    REQUIRE(depth.status == 0);
    CHECK_THAT(depth.output, Catch::Contains("depth-first: ") && Catch::Contains("criterion calls"));
    for (const std::string budget : {" --breadth-first-elements 4194304", " --breadth-first-elements 64"}) {
        const test::Run breadth = test::run(cli + job + " -o b.tets --traversal breadth-first" + budget);
        INFO(breadth.output);
        REQUIRE(breadth.status == 0);
        CHECK_THAT(breadth.output, Catch::Contains("breadth-first: ") && Catch::Contains("criterion calls"));
        CHECK((breadth.output.find("refined depth-first") != std::string::npos) == (budget.ends_with(" 64")));
        CHECK(TetsReader((dir / "b.tets").string()).summary().digest ==
              TetsReader((dir / "d.tets").string()).summary().digest);
        fs::remove(dir / "b.tets");
    }
    for (const std::string bad : {" --traversal sideways", " --breadth-first-elements 63 --traversal breadth-first",
                                  " --breadth-first-elements 1000"}) {
        const test::Run r = test::run(cli + job + " -o x.tets" + bad);
        CHECK(r.status != 0);
        CHECK_THAT(r.output, Catch::Contains(bad.substr(1, bad.find(' ', 1) - 1)));
        CHECK_FALSE(fs::exists(dir / "x.tets"));
    }
}

TEST_CASE("cli: refine's and grid's defaults are in proportion to the input, so a mesh in other units refines alike",
          "[stream][cli][reliability]") {
    const auto dir = test::work_dir("cli_relative_defaults");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    REQUIRE(test::run(cli + " gen box --cells 2 -o unit.tets --quiet").status == 0);
    REQUIRE(test::run(cli + " export unit.tets -o unit.mesh --quiet").status == 0);
    // The same mesh in other units: x 1024 + 512 (exact in binary).
    REQUIRE(test::run("cd " + dir.string() +
                      " && awk 'v > 0 && NF == 4 { printf \"%.17g %.17g %.17g %s\\n\", $1 * 1024 + 512, "
                      "$2 * 1024 + 512, $3 * 1024 + 512, $4; v--; next } /^Vertices/ { print; getline; print; "
                      "v = $1; next } { print }' unit.mesh > big.mesh")
                .status == 0);
    REQUIRE(test::run(cli + " import big.mesh -o big.tets --quiet").status == 0);
    const test::Run unit = test::run(cli + " refine unit.tets -o u.tets --max-level 6 --quiet");
    const test::Run big = test::run(cli + " refine big.tets -o b.tets --max-level 6 --quiet");
    INFO(unit.output << big.output);
    REQUIRE(unit.status == 0);
    REQUIRE(big.status == 0);
    CHECK_THAT(big.output, Catch::Contains("defaults for a mesh of size 1024: --min-length 5.12, built-in sphere "
                                           "centre (1024, 1024, 1024) radius 307.2"));
    CHECK_THAT(unit.output, !Catch::Contains("defaults for a mesh"));
    auto leaves = [](const std::string& out) {
        const auto end = out.find(" leaves from"), start = out.rfind(' ', end - 1) + 1;
        return out.substr(start, end - start);
    };
    CHECK(leaves(big.output) == leaves(unit.output));
    CHECK_THAT(unit.output, !Catch::Contains(" 48 leaves"));  // it refined
    // A grid of another size gets the default shape's resolution.
    const test::Run grid = test::run(cli + " grid sphere --radius 300 -o big.vdb");
    CHECK(grid.status == 0);
    CHECK_THAT(grid.output, Catch::Contains("voxel 2.5,"));
}
