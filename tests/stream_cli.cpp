// Tests of the command-line program's guards (stream/src/main.cpp and the
// jobs it runs): what cannot work is refused before it allocates, with a
// message that says why, and what is capped says so.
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
        {"sphere --radius 1e30", "more than half this machine's"},
        {"sphere --radius nan", "is not a finite number"},
        {"sphere --voxel 1e30", "smaller than two voxels"},
        {"sphere --center 0.5 nan 0.5", "--center must be finite"},
        {"box --half-width 1000", "more than half this machine's"},
        {"box --min 0 0 0 --max 1 0 1", "--max must exceed --min"},
        {"platonic --scale 1e20", "more than half this machine's"},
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
