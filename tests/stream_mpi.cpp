// Tests of the MPI driver (stream/mpi/): `mpirun -np K tetstream-mpi refine`
// gives the single run's leaves and digest for K = 1, 2, 3, `verify` on K
// ranks the single process's report and verdict, `export` of a .pvtu on K
// ranks the single process's bytes, and a job that
// loses a rank (SIGKILL) or is stopped (SIGTERM to mpirun) resumes to the
// same digest with the same command.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

#include "stream_check.h"
#include "tetstream/stream/dataset.h"
#include "tetstream/stream/tets_file.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

/// mpirun as the tests run it: every rank on this machine (--oversubscribe:
/// more ranks than cores), as root where CI runs as root. Under the
/// sanitizers, without LeakSanitizer: Open MPI's components keep what they
/// allocate until the process ends, through dlopen'ed code no suppression
/// can name (the library code the driver runs is leak-checked through
/// tetstream's own tests). Elsewhere the variable does nothing. Open MPI's
/// shared-memory transport copies without cross-process reads, which
/// containers often forbid.
std::string mpirun(int ranks) {
    return std::string("ASAN_OPTIONS=detect_leaks=0 OMPI_MCA_btl_vader_single_copy_mechanism=none ") +
           TETSTREAM_MPIEXEC + " --oversubscribe" +
           (::geteuid() == 0 ? " --allow-run-as-root" : "") +
           " -np " + std::to_string(ranks) + " " + TETSTREAM_MPI_CLI;
}

/// Runs `command` in the background (its own process group) until `dir`
/// holds `parts` parts, then sends `signal_number` to what `target` picks:
/// the group (mpirun and its ranks), or one rank. Returns whether the run
/// was caught before it ended.
bool interrupt(const std::string& command, const fs::path& dir, std::size_t parts, int signal_number, bool one_rank) {
    // posix_spawn, not fork: the test process has threads (and atfork
    // handlers) that a forked child could deadlock on.
    const std::string quiet = command + " > /dev/null 2>&1";
    const char* argv[] = {"sh", "-c", quiet.c_str(), nullptr};
    posix_spawnattr_t attributes;
    posix_spawnattr_init(&attributes);
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP);
    posix_spawnattr_setpgroup(&attributes, 0);  // its own group: mpirun and the ranks get one signal
    pid_t pid = -1;
    const int spawned = ::posix_spawn(&pid, "/bin/sh", nullptr, &attributes, const_cast<char* const*>(argv), environ);
    posix_spawnattr_destroy(&attributes);
    REQUIRE(spawned == 0);

    bool caught = false;
    for (int i = 0; i < 30000 && !caught; ++i) {
        int status = 0;
        if (::waitpid(pid, &status, WNOHANG) == pid) return false;
        caught = test::files_named(dir, "unit-") >= parts;
        if (!caught) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (one_rank)  // a node lost: one rank killed, the others ended by mpirun
        // (mp[i]: the pattern does not match the shell that runs pkill)
        CHECK(test::run("pkill -KILL -n -f 'tetstream-mp[i] refine.* " + dir.filename().string() + "'").status == 0);
    else
        ::kill(-pid, signal_number);
    int status = 0;
    REQUIRE(::waitpid(pid, &status, 0) == pid);
    CHECK(!(WIFEXITED(status) && WEXITSTATUS(status) == 0));
    return caught;
}

}  // namespace

TEST_CASE("mpi: 1, 2 and 3 ranks give the single run's leaves and digest, and the dataset verifies",
          "[stream][mpi][dataset][cli]") {
    const auto dir = test::work_dir("mpi_ranks");
    const std::string cli = "cd " + dir.string() + " && ";
    REQUIRE(test::run(cli + test::cli() + " gen box --cells 12 --chunk-tets 3000 -o box.tets --quiet").status == 0);
    REQUIRE(test::run(cli + test::cli() + " refine box.tets -o single.tets --min-length 0.01 --quiet").status == 0);
    const std::string single = test::content_digest((dir / "single.tets").string());
    for (const int ranks : {1, 2, 3}) {
        INFO(ranks << " ranks");
        const std::string ds = std::to_string(ranks) + "_ranks";
        const test::Run r = test::run(cli + mpirun(ranks) + " refine box.tets -o " + ds + " --min-length 0.01 --quiet");
        REQUIRE(r.status == 0);
        CHECK_THAT(r.output, Catch::Contains("refined on " + std::to_string(ranks) + " ranks"));
        CHECK(test::content_digest((dir / ds).string()) == single);
        CHECK(test::run(cli + test::cli() + " verify " + ds + " --input box.tets").status == 0);
    }
    // Run again: everything is kept, nothing refined.
    const test::Run again = test::run(cli + mpirun(2) + " refine box.tets -o 2_ranks --min-length 0.01 --quiet");
    REQUIRE(again.status == 0);
    const std::size_t units = read_manifest((dir / "2_ranks").string()).units.size();
    CHECK_THAT(again.output, Catch::Contains("0 units refined") && Catch::Contains(std::to_string(units) + " kept"));
    // Not a dataset, or a shard option: refused by every rank alike.
    const test::Run file = test::run(cli + mpirun(2) + " refine box.tets -o f.tets --quiet");
    CHECK(file.status != 0);
    CHECK_THAT(file.output, Catch::Contains("tetstream-mpi writes a dataset"));
}

TEST_CASE("mpi: verify on 1, 2 and 3 ranks reports what one process reports, and fails as it fails, export writes its bytes",
          "[stream][mpi][dataset][cli]") {
    const auto dir = test::work_dir("mpi_verify");
    const std::string cli = "cd " + dir.string() + " && ";
    REQUIRE(test::run(cli + test::cli() + " gen box --cells 8 --chunk-tets 200 -o box.tets --quiet").status == 0);
    REQUIRE(test::run(cli + test::cli() + " refine box.tets -o ds --shard 0/1 --min-length 0.015 --quiet").status == 0);
    REQUIRE(test::run(cli + test::cli() + " merge ds -o one.tets --quiet").status == 0);
    // A leaf inverted in one chunk (its checksum sound): a failure to report.
    const std::uint64_t middle = TetsReader((dir / "one.tets").string()).chunk_count() / 2;
    test::rewrite_chunks((dir / "one.tets").string(), (dir / "bad.tets").string(), [&](std::uint64_t k, ChunkData& c) {
        if (k == middle) std::swap(c.tets[0].v[0], c.tets[0].v[1]);
    });
    for (const std::string leaves : {"ds", "bad.tets"}) {
        const std::string verify = " verify " + leaves + " --input box.tets --quiet";
        const test::Run single = test::run(cli + test::cli() + verify);
        CHECK(single.status == (leaves == "ds" ? 0 : 1));
        const std::string summary = single.output.substr(0, single.output.find('\n'));
        for (const int ranks : {1, 2, 3}) {
            INFO(leaves << ", " << ranks << " ranks");
            const test::Run r = test::run(cli + mpirun(ranks) + verify);
            CHECK(r.status == single.status);
            CHECK_THAT(r.output, Catch::Contains(summary) && Catch::Contains("checked on " + std::to_string(ranks) +
                                                                             " ranks"));
            if (leaves == "ds") CHECK_THAT(r.output, Catch::Contains(single.output));
            else CHECK_THAT(r.output, Catch::Contains("is inverted") && Catch::Contains("verify: FAILED"));
        }
    }
    // Export: a .pvtu's pieces written by the ranks, the bytes of one process's.
    REQUIRE(test::run(cli + "mkdir -p single && " + test::cli() + " export ds -o single/ds.pvtu --quiet").status == 0);
    for (const int ranks : {2, 3}) {
        INFO(ranks << " ranks, export");
        const std::string out = "ranks" + std::to_string(ranks);
        fs::create_directories(dir / out);
        const test::Run r = test::run(cli + mpirun(ranks) + " export ds -o " + out + "/ds.pvtu --quiet");
        REQUIRE(r.status == 0);
        CHECK_THAT(r.output, Catch::Contains("written on " + std::to_string(ranks) + " ranks"));
        std::size_t files = 0;
        for (const auto& entry : fs::directory_iterator(dir / "single")) {
            ++files;
            CHECK(test::run("cmp " + entry.path().string() + " " + (dir / out / entry.path().filename()).string())
                      .status == 0);
        }
        CHECK(files == read_manifest((dir / "ds").string()).units.size() + 1);  // a piece a part, and the index
        CHECK(static_cast<std::size_t>(std::distance(fs::directory_iterator(dir / out), fs::directory_iterator())) ==
              files);  // and nothing else: no temporary left
    }
    const test::Run vtu = test::run(cli + mpirun(2) + " export ds -o ds.vtu --quiet");
    CHECK(vtu.status != 0);
    CHECK_THAT(vtu.output, Catch::Contains("tetstream-mpi export writes a .pvtu"));

    // A part damaged on disk: the rank that reads it names the part and the chunk.
    const fs::path part = dir / "ds" / "unit-000000.tets";
    REQUIRE(fs::exists(part));
    {
        std::fstream f(part, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(static_cast<std::streamoff>(fs::file_size(part) / 2));  // inside a chunk
        f.put('\x5a');
    }
    const test::Run damaged = test::run(cli + mpirun(2) + " verify ds --quiet");
    CHECK(damaged.status != 0);
    CHECK_THAT(damaged.output, Catch::Contains("unit-000000.tets") && Catch::Contains("chunk"));
}

TEST_CASE("mpi: a job that loses a rank or is stopped, run again, gives the uninterrupted digest",
          "[stream][mpi][dataset][cli][reliability]") {
    const auto dir = test::work_dir("mpi_resume");
    const std::string cli = "cd " + dir.string() + " && ";
    REQUIRE(test::run(cli + test::cli() + " gen box --cells 12 --chunk-tets 3000 -o box.tets --quiet").status == 0);
    const std::string job = " refine box.tets --min-length 0.003 --threads 1 --quiet -o ";
    REQUIRE(test::run(cli + test::cli() + job + "single.tets").status == 0);
    const std::string single = test::content_digest((dir / "single.tets").string());
    fs::remove(dir / "single.tets");
    CHECK(interrupt(cli + mpirun(2) + job + "ds", dir / "ds", 5, SIGKILL, true));
    CHECK(interrupt(cli + mpirun(2) + job + "ds", dir / "ds", 25, SIGTERM, false));
    const DatasetStatus part_way = dataset_status((dir / "ds").string());
    CHECK(part_way.faulty.empty());
    CHECK_FALSE(part_way.missing.empty());
    const test::Run r = test::run(cli + mpirun(3) + job + "ds");
    REQUIRE(r.status == 0);
    CHECK(test::content_digest((dir / "ds").string()) == single);
}
