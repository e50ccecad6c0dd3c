// Tests of datasets (stream/dataset.h, dataset_job.h) through the command
// line, as a cluster user runs them: shards in any order give the single
// run's leaves and digest, the parts verify together against the input, a
// killed or stopped shard resumes to the same digest, and a missing,
// damaged or foreign part is named.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <random>
#include <thread>
#include <tuple>

#include "stream_check.h"
#include "tetstream/stream/dataset.h"
#include "tetstream/stream/dataset_job.h"
#include "tetstream/stream/surface_mesh.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

std::size_t temporaries_in(const fs::path& dir) {
    std::size_t n = 0;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
        n += e.path().extension() == ".tmp";
    return n;
}

/// Starts `tetstream refine IN -o DIR args...` in the background.
pid_t start_refine(const fs::path& in, const fs::path& dir, std::vector<std::string> args) {
    std::vector<std::string> argv{TETSTREAM_CLI, "refine", in.string(), "-o", dir.string(), "--quiet"};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> c;
    for (std::string& a : argv)
        c.push_back(a.data());
    c.push_back(nullptr);
    // posix_spawn, not fork: the test process has threads (and atfork
    // handlers) that a forked child could deadlock on. Its summary lines go
    // to /dev/null: the test reads the directory.
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    pid_t pid = -1;
    const int spawned = ::posix_spawn(&pid, TETSTREAM_CLI, &actions, nullptr, c.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    REQUIRE(spawned == 0);
    return pid;
}

/// Waits until `dir` holds at least `parts` parts; false if the run ended first.
bool wait_for_parts(pid_t pid, const fs::path& dir, std::size_t parts) {
    for (int i = 0; i < 30000; ++i) {
        if (test::files_named(dir, "unit-") >= parts) return true;
        int status = 0;
        if (::waitpid(pid, &status, WNOHANG) == pid) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
}

struct Workload {
    fs::path dir, box;
    std::string single_digest;
};

/// A box of 10,368 tetrahedra in 8 chunks (48 work blocks, about 45 units) and the digest
/// of its single-file refinement with `refine_args`.
Workload workload(const std::string& name, const std::string& refine_args) {
    Workload w;
    w.dir = test::work_dir(name);
    w.box = w.dir / "box.tets";
    const std::string cli = "cd " + w.dir.string() + " && " + test::cli();
    REQUIRE(test::run(cli + " gen box --cells 12 --chunk-tets 3000 -o box.tets --quiet").status == 0);
    REQUIRE(test::run(cli + " refine box.tets -o single.tets --quiet " + refine_args).status == 0);
    w.single_digest = test::content_digest((w.dir / "single.tets").string());
    REQUIRE(w.single_digest != "none");
    fs::remove(w.dir / "single.tets");
    return w;
}

}  // namespace

TEST_CASE("dataset: shards 1, 2 and 7 run in shuffled order give the single run's leaves, verify together and merge",
          "[stream][dataset][cli]") {
    const Workload w = workload("dataset_shards", "--min-length 0.02");
    const std::string cli = "cd " + w.dir.string() + " && " + test::cli();
    std::mt19937 rng(7);
    for (const int shards : {1, 2, 7}) {
        INFO(shards << " shards");
        const std::string dir = "ds" + std::to_string(shards);
        std::vector<int> order(static_cast<std::size_t>(shards));
        std::iota(order.begin(), order.end(), 0);
        std::shuffle(order.begin(), order.end(), rng);
        for (const int s : order) {
            const test::Run r = test::run(cli + " refine box.tets -o " + dir + " --min-length 0.02 --quiet --shard " +
                                          std::to_string(s) + "/" + std::to_string(shards));
            REQUIRE(r.status == 0);
            CHECK_THAT(r.output, Catch::Contains("shard " + std::to_string(s) + "/" + std::to_string(shards)));
        }
        CHECK(test::content_digest((w.dir / dir).string()) == w.single_digest);
        const test::Run v = test::run(cli + " verify " + dir + " --input box.tets");
        CHECK(v.status == 0);
        CHECK_THAT(v.output, Catch::Contains("10368 input tetrahedra covered"));
        const test::Run m = test::run(cli + " merge " + dir + " -o merged" + std::to_string(shards) + ".tets --quiet");
        REQUIRE(m.status == 0);
        const std::string merged = (w.dir / ("merged" + std::to_string(shards) + ".tets")).string();
        CHECK(test::content_digest("--check " + merged) == w.single_digest);
    }
    // verify, then the independent conformity check, over the parts read
    // as one file: faces between parts (and chunks) match.
    test::require_verified((w.dir / "ds7").string(), w.box.string());
    // One piece of the .pvtu per part.
    const test::Run e = test::run(cli + " export ds7 -o p.pvtu --quiet");
    REQUIRE(e.status == 0);
    const DatasetManifest manifest = read_manifest((w.dir / "ds7").string());
    std::ifstream pvtu(w.dir / "p.pvtu");
    const std::string xml((std::istreambuf_iterator<char>(pvtu)), std::istreambuf_iterator<char>());
    std::size_t pieces = 0;
    for (std::size_t at = xml.find("<Piece "); at != std::string::npos; at = xml.find("<Piece ", at + 1))
        ++pieces;
    CHECK(pieces == manifest.units.size());
}

TEST_CASE("dataset: shards of an adaptive refinement get about equal work", "[stream][dataset][cli]") {
    // The sphere workload: 48,000 tetrahedra, the work where the surface is.
    const auto dir = test::work_dir("dataset_balance");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    REQUIRE(test::run(cli + " gen box --cells 20 -o box.tets --quiet").status == 0);
    for (const int shards : {4, 7}) {
        INFO(shards << " shards");
        std::vector<std::uint64_t> leaves;
        for (int s = 0; s < shards; ++s) {
            const std::string ds = std::to_string(shards) + "_shards";
            REQUIRE(test::run(cli + " refine box.tets -o " + ds + " --quiet --shard " + std::to_string(s) + "/" +
                              std::to_string(shards) + " --report r.json")
                        .status == 0);
            std::ifstream report(dir / "r.json");
            const std::string text((std::istreambuf_iterator<char>(report)), std::istreambuf_iterator<char>());
            const auto at = text.find("\"shard_leaves\":");
            REQUIRE(at != std::string::npos);
            leaves.push_back(std::stoull(text.substr(text.find_first_of("0123456789", at))));
        }
        const double mean = double(std::accumulate(leaves.begin(), leaves.end(), std::uint64_t(0))) / shards;
        const double largest = double(*std::max_element(leaves.begin(), leaves.end()));
        CHECK(largest <= 1.25 * mean);
    }
}

TEST_CASE("dataset: a shard killed at several points, then run again, gives the uninterrupted digest",
          "[stream][dataset][cli][reliability]") {
    const Workload w = workload("dataset_kill", "--min-length 0.003");
    const fs::path ds = w.dir / "ds";
    // Killed with SIGKILL after 4, then after 20 of the about 45 parts (each time
    // on one thread, so the run is long enough to be caught).
    for (const std::size_t parts : {4u, 20u}) {
        INFO("killed after " << parts << " parts");
        const pid_t pid = start_refine(w.box, ds, {"--min-length", "0.003", "--threads", "1"});
        const bool caught = wait_for_parts(pid, ds, parts);
        ::kill(pid, SIGKILL);
        int status = 0;
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        CHECK(caught);
        CHECK(WIFSIGNALED(status));
    }
    // The rerun keeps the parts, removes the temporaries, does the rest.
    const test::Run r = test::run(test::cli() + " refine " + w.box.string() + " -o " + ds.string() +
                                  " --min-length 0.003 --quiet");
    REQUIRE(r.status == 0);
    CHECK_THAT(r.output, Catch::Contains("kept"));
    CHECK(temporaries_in(ds) == 0);
    CHECK(test::content_digest(ds.string()) == w.single_digest);

    SECTION("SIGTERM stops within 5 s, leaves only complete parts, and the run resumes") {
        const fs::path ts = w.dir / "ts";
        const pid_t pid = start_refine(w.box, ts, {"--min-length", "0.003", "--threads", "1"});
        REQUIRE(wait_for_parts(pid, ts, 6));
        const auto sent = std::chrono::steady_clock::now();
        ::kill(pid, SIGTERM);
        int status = 0;
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - sent).count();
        CHECK(seconds < 5.0);
        REQUIRE(WIFEXITED(status));
        CHECK(WEXITSTATUS(status) == 128 + SIGTERM);
        CHECK(temporaries_in(ts) == 0);
        const DatasetStatus part_way = dataset_status(ts.string());
        CHECK(part_way.faulty.empty());
        CHECK_FALSE(part_way.missing.empty());
        REQUIRE(test::run(test::cli() + " refine " + w.box.string() + " -o " + ts.string() +
                          " --min-length 0.003 --quiet")
                    .status == 0);
        CHECK(test::content_digest(ts.string()) == w.single_digest);
    }
}

TEST_CASE("dataset: a missing, damaged or foreign part, an edited manifest or another job's options are named",
          "[stream][dataset][cli][reliability]") {
    const Workload w = workload("dataset_faults", "--min-length 0.02");
    const std::string cli = "cd " + w.dir.string() + " && " + test::cli();
    const std::string job = " --min-length 0.02 --quiet";
    REQUIRE(test::run(cli + " refine box.tets -o ds" + job).status == 0);
    REQUIRE(test::run(cli + " refine box.tets -o other --min-length 0.05 --quiet").status == 0);

    // Missing: info says which and fails; verify, export and merge refuse.
    fs::rename(w.dir / "ds" / "unit-000003.tets", w.dir / "saved.tets");
    const test::Run info = test::run(cli + " info ds");
    CHECK(info.status != 0);
    CHECK_THAT(info.output, Catch::Contains("missing        1 units: 3"));
    for (const std::string command : {" verify ds", " export ds -o x.vtu", " merge ds -o x.tets"}) {
        INFO(command);
        const test::Run r = test::run(cli + command);
        CHECK(r.status != 0);
        CHECK_THAT(r.output, Catch::Contains("incomplete dataset: 1 of") && Catch::Contains("units 3)"));
        CHECK_FALSE(fs::exists(w.dir / "x.vtu"));
        CHECK_FALSE(fs::exists(w.dir / "x.tets"));
    }
    // Foreign: another job's unit 3 in its place.
    fs::copy_file(w.dir / "other" / "unit-000003.tets", w.dir / "ds" / "unit-000003.tets");
    const test::Run foreign = test::run(cli + " verify ds");
    CHECK(foreign.status != 0);
    CHECK_THAT(foreign.output, Catch::Contains("unit-000003.tets: not unit 3 of this dataset"));
    // Damaged: a part cut short. Reading names it; the shard's rerun
    // replaces it and the foreign one, and keeps the rest.
    fs::resize_file(w.dir / "ds" / "unit-000005.tets", fs::file_size(w.dir / "ds" / "unit-000005.tets") / 2);
    const test::Run rerun = test::run(cli + " refine box.tets -o ds" + job);
    REQUIRE(rerun.status == 0);
    CHECK_THAT(rerun.output, Catch::Contains("refined again: ") && Catch::Contains("unit-000005.tets") &&
                                 Catch::Contains("unit-000003.tets"));
    CHECK(test::content_digest((w.dir / "ds").string()) == w.single_digest);

    // Another job's options, or another input, into the same directory.
    const test::Run options = test::run(cli + " refine box.tets -o ds --min-length 0.03 --quiet");
    CHECK(options.status != 0);
    CHECK_THAT(options.output, Catch::Contains("holds a dataset of another job: its options differ"));
    REQUIRE(test::run(cli + " gen box --cells 3 -o small.tets --quiet").status == 0);
    const test::Run input = test::run(cli + " refine small.tets -o ds" + job);
    CHECK(input.status != 0);
    CHECK_THAT(input.output, Catch::Contains("made from another input"));
    // --restart discards it on purpose.
    REQUIRE(test::run(cli + " refine small.tets -o ds --restart" + job).status == 0);
    REQUIRE(test::run(cli + " refine small.tets -o small_single.tets" + job).status == 0);
    CHECK(test::content_digest((w.dir / "ds").string()) ==
          test::content_digest((w.dir / "small_single.tets").string()));

    // An edited manifest.
    {
        std::fstream m(w.dir / "ds" / "dataset.json", std::ios::in | std::ios::out | std::ios::binary);
        std::string text((std::istreambuf_iterator<char>(m)), std::istreambuf_iterator<char>());
        text.replace(text.find("\"tets\""), 6, "\"tetz\"");
        m.seekp(0);
        m << text;
    }
    const test::Run edited = test::run(cli + " info ds");
    CHECK(edited.status != 0);
    CHECK_THAT(edited.output, Catch::Contains("dataset.json: malformed manifest"));
    // A directory that is not a dataset, and an output inside the input's dataset.
    fs::create_directories(w.dir / "empty");
    CHECK_THAT(test::run(cli + " info empty").output, Catch::Contains("not a dataset"));
    CHECK_THAT(test::run(cli + " merge other -o other/m.tets").output, Catch::Contains("inside the input dataset"));
    // --shard, --restart and --units need a directory output; --chunks does not combine with one.
    CHECK_THAT(test::run(cli + " refine box.tets -o f.tets --shard 0/2" + job).output,
               Catch::Contains("write a dataset"));
    CHECK_THAT(test::run(cli + " refine box.tets -o ds2 --chunks 0:1" + job).output, Catch::Contains("--shard I/N"));
    for (const std::string bad : {"2/2", "1/0", "a/3", "1", "-1/3", "1/3/4"}) {
        INFO("--shard " << bad);
        const test::Run r = test::run(cli + " refine box.tets -o ds3 --shard " + bad + job);
        CHECK(r.status != 0);
        CHECK_THAT(r.output, Catch::Contains("--shard"));
    }
    CHECK_FALSE(fs::exists(w.dir / "ds3"));
}

TEST_CASE("dataset: --shard auto reads a Slurm array task's variables and is an error outside an array job",
          "[stream][dataset][cli]") {
    const Workload w = workload("dataset_slurm", "--min-length 0.02");
    const std::string cli = "cd " + w.dir.string() + " && env -u SLURM_ARRAY_TASK_ID -u SLURM_ARRAY_TASK_MIN "
                            "-u SLURM_ARRAY_TASK_COUNT -u SLURM_ARRAY_TASK_STEP ";
    const std::string job = " refine box.tets -o ds --shard auto --min-length 0.02 --quiet";
    const test::Run outside = test::run(cli + test::cli() + job);
    CHECK(outside.status != 0);
    CHECK_THAT(outside.output, Catch::Contains("not a task of a Slurm array job"));
    // An array 10-16:3 has tasks 10, 13, 16: shards 0, 1, 2 of 3.
    for (const int id : {16, 10, 13}) {
        const test::Run r = test::run(cli + "SLURM_ARRAY_TASK_ID=" + std::to_string(id) +
                                      " SLURM_ARRAY_TASK_MIN=10 SLURM_ARRAY_TASK_COUNT=3 SLURM_ARRAY_TASK_STEP=3 " +
                                      test::cli() + job);
        REQUIRE(r.status == 0);
        CHECK_THAT(r.output, Catch::Contains("shard " + std::to_string((id - 10) / 3) + "/3"));
    }
    CHECK(test::content_digest((w.dir / "ds").string()) == w.single_digest);
    const test::Run list = test::run(cli + "SLURM_ARRAY_TASK_ID=4 SLURM_ARRAY_TASK_MIN=1 SLURM_ARRAY_TASK_COUNT=3 " +
                                     test::cli() + job);
    CHECK(list.status != 0);
    CHECK_THAT(list.output, Catch::Contains("consecutive task numbers"));
}

TEST_CASE("dataset: two runs of the same shard at once both finish, and the parts are one run's",
          "[stream][dataset][cli][reliability]") {
    const Workload w = workload("dataset_twice", "--min-length 0.004");
    const fs::path ds = w.dir / "ds";
    const pid_t a = start_refine(w.box, ds, {"--min-length", "0.004"});
    const pid_t b = start_refine(w.box, ds, {"--min-length", "0.004"});
    for (const pid_t pid : {a, b}) {
        int status = 0;
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        CHECK(WIFEXITED(status));
        CHECK(WEXITSTATUS(status) == 0);
    }
    CHECK(temporaries_in(ds) == 0);
    CHECK(test::content_digest("--check " + ds.string()) == w.single_digest);
}

TEST_CASE("dataset: units are of equal estimated cost and shards of equal shares", "[stream][dataset]") {
    const std::vector<std::uint64_t> costs{1, 1, 1, 1, 100, 1, 1, 1, 1, 1, 50, 50, 1, 1};
    const std::vector<DatasetUnit> units = plan_units(costs, 4);
    REQUIRE(!units.empty());
    CHECK(units.size() <= 4);
    std::uint64_t next = 0, total = 0;
    for (const DatasetUnit& u : units) {
        CHECK(u.first_block == next);
        CHECK(u.end_block > u.first_block);
        next = u.end_block;
        total += u.cost;
    }
    CHECK(next == costs.size());
    CHECK(total == std::accumulate(costs.begin(), costs.end(), std::uint64_t(0)));
    for (std::uint64_t n = 1; n <= 6; ++n) {
        std::uint64_t expected = 0;
        for (std::uint64_t s = 0; s < n; ++s) {
            const UnitRange r = shard_units(units, s, n);
            CHECK(r.first == expected);
            expected = r.end;
        }
        CHECK(expected == units.size());
    }
    CHECK_THROWS_AS(shard_units(units, 3, 3), SettingError);
    CHECK(parse_shard("3/7").index == 3);
    CHECK_THROWS_AS(parse_shard("7/7"), SettingError);
    CHECK(unit_list({1, 2, 3, 7, 9, 10}) == "1-3, 7, 9-10");
}

TEST_CASE(
    "dataset: Fig. 4's points and edge marks in shards give the single run's leaves, and each small sphere's "
    "surface is closed",
    "[stream][dataset][cli][inner_points][edge_marks]") {
    // The small-sphere workload as docs/criteria.md runs it: two spheres far
    // smaller than the cells, one inside a tetrahedron, one about a face
    // between two chunks. No edge crosses either.
    const auto dir = test::work_dir("dataset_inner_points");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    REQUIRE(test::run(cli + " gen box --cells 4 --chunk-tets 96 -o box.tets --quiet").status == 0);
    REQUIRE(test::run(cli + " grid sphere --center 0.1875 0.125 0.0625 --radius 0.02 --voxel 0.004 --name inside "
                            "-o inside.vdb")
                .status == 0);
    REQUIRE(test::run(cli + " grid sphere --center 0.33333333 0.5 0.41666667 --radius 0.015 --voxel 0.003 "
                            "--name seam -o seam.vdb")
                .status == 0);
    const std::string rules = " --grid inside.vdb --grid seam.vdb --split crossing@inside --split crossing@seam";
    const test::Run edges = test::run(cli + " refine box.tets -o edges.tets --quiet" + rules);
    REQUIRE(edges.status == 0);
    CHECK_THAT(edges.output, Catch::Contains("384 leaves") && Catch::Contains("no edge was split"));
    for (const std::string form : {"inner", "marks"}) {
        INFO("--split " << form);
        const std::string leaves = form + ".tets", ds = form + "_ds";
        const test::Run single =
            test::run(cli + " refine box.tets -o " + leaves + " --quiet" + rules + " --split " + form);
        REQUIRE(single.status == 0);
        CHECK_THAT(single.output, Catch::Contains(form == "inner" ? "face splits" : "edges marked in"));
        for (const char* shard : {"2/3", "0/3", "1/3"})
            REQUIRE(test::run(cli + " refine box.tets -o " + ds + " --quiet" + rules + " --split " + form +
                              " --shard " + shard)
                        .status == 0);
        CHECK(test::content_digest((dir / ds).string()) == test::content_digest((dir / leaves).string()));
        CHECK(test::run(cli + " verify " + ds + " --input box.tets").status == 0);
        // The independent check over the parts read as one file.
        test::require_verified((dir / ds).string(), (dir / "box.tets").string());
        // One closed sphere each: every edge in two triangles, V - E + F = 2,
        // and half the points within a quarter radius of the sphere (some
        // of the leaves' edges across it stay long under the shape rule,
        // as a crossing's do, and cut it far from the sphere).
        for (const auto& [name, center, radius] : {std::tuple{"inside", Vec3{0.1875, 0.125, 0.0625}, 0.02},
                                                   std::tuple{"seam", Vec3{1 / 3.0, 0.5, 5 / 12.0}, 0.015}}) {
            INFO(name);
            const std::string obj = form + "_" + name + ".obj";
            REQUIRE(test::run(cli + " surface " + ds + " --attribute " + name + " -o " + obj + " --quiet").status == 0);
            const SurfaceMesh s = read_surface((dir / obj).string());
            CHECK(s.triangles.size() > 100);
            const SurfaceEdges e = count_unpaired_edges(s);
            CHECK(e.open == 0);
            CHECK(e.non_manifold == 0);
            CHECK(2 * std::int64_t(s.points.size()) - std::int64_t(s.triangles.size()) == 4);
            std::vector<double> distance;
            for (const auto& p : s.points)
                distance.push_back(std::abs(std::sqrt(squared_distance({p[0], p[1], p[2]}, center)) - radius));
            std::nth_element(distance.begin(), distance.begin() + std::ptrdiff_t(distance.size() / 2), distance.end());
            CHECK(distance[distance.size() / 2] < radius / 4);
        }
    }
}
