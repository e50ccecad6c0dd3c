// Tests of stream/atomic_file.h and of what the command line does with it:
// outputs appear only when complete, no input is ever overwritten, nothing
// is left behind by an error or a signal, and a file that is not what it
// claims to be is refused before any work. Each hostile case expects a clear
// error, an exit status, and the files it must leave untouched.
#include <signal.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "stream_check.h"
#include "tetstream/stream/atomic_file.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

std::set<std::string> listing(const fs::path& dir) {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir))
        names.insert(e.path().filename().string());
    return names;
}

/// A small input mesh and its leaves, made by the command line.
struct SmallJob {
    fs::path dir;
    std::string box, leaves;
};
SmallJob small_job(const std::string& name) {
    SmallJob f{test::work_dir(name), "", ""};
    f.box = (f.dir / "box.tets").string();
    f.leaves = (f.dir / "leaves.tets").string();
    REQUIRE(test::run(test::cli() + " gen box --cells 3 -o " + f.box + " --quiet").status == 0);
    REQUIRE(test::run(test::cli() + " refine " + f.box + " -o " + f.leaves + " --min-length 0.1 --quiet").status ==
            0);
    return f;
}

}  // namespace

TEST_CASE("atomic_file: an output appears only when committed, and an uncommitted one leaves nothing",
          "[stream][atomic_file][reliability]") {
    const auto dir = test::work_dir("atomic_commit");
    const fs::path target = dir / "out.bin";
    {
        AtomicOutputFile out(target.string());
        out.write("hello", 5);
        CHECK_FALSE(fs::exists(target));
        CHECK(fs::exists(out.temporary()));
        CHECK(fs::path(out.temporary()).parent_path() == dir);
        out.commit();
    }
    CHECK(test::file_bytes(target) == "hello");
    CHECK(listing(dir) == std::set<std::string>{"out.bin"});
    {
        AtomicOutputFile out(target.string());
        out.write("partial", 7);
    }  // destroyed without commit: the old file stays, no temporary
    CHECK(test::file_bytes(target) == "hello");
    CHECK(listing(dir) == std::set<std::string>{"out.bin"});
    {
        ScratchFile scratch(dir.string(), "spool");
        std::fputs("scratch", scratch.stream());
        CHECK(listing(dir) == std::set<std::string>{"out.bin"});  // unlinked at once
    }
}

TEST_CASE("atomic_file: a planted link is never written through, and two writers never mix",
          "[stream][atomic_file][reliability]") {
    const auto dir = test::work_dir("atomic_links");
    test::write_file(dir / "precious.tets", "precious");
    // The names older versions wrote to, planted as links to a precious file.
    fs::create_symlink(dir / "precious.tets", dir / "o.tets.partial");
    fs::create_symlink(dir / "precious.tets", dir / "o.tets");
    {
        AtomicOutputFile out((dir / "o.tets").string());
        out.write("new", 3);
        out.commit();
    }
    CHECK(test::file_bytes(dir / "precious.tets") == "precious");
    CHECK_FALSE(fs::is_symlink(dir / "o.tets"));  // the link was replaced, not followed
    CHECK(test::file_bytes(dir / "o.tets") == "new");

    // Two writers of one target at once: each its own temporary; the target
    // is one writer's whole content.
    const std::string a(1 << 20, 'a'), b(1 << 20, 'b');
    std::thread ta([&] {
        AtomicOutputFile out((dir / "race.bin").string());
        for (int i = 0; i < 8; ++i)
            out.write(a.data(), a.size());
        out.commit();
    });
    std::thread tb([&] {
        AtomicOutputFile out((dir / "race.bin").string());
        for (int i = 0; i < 8; ++i)
            out.write(b.data(), b.size());
        out.commit();
    });
    ta.join();
    tb.join();
    const std::string got = test::file_bytes(dir / "race.bin");
    REQUIRE(got.size() == 8 * a.size());
    CHECK((got.find_first_not_of('a') == std::string::npos || got.find_first_not_of('b') == std::string::npos));
    CHECK(listing(dir) == std::set<std::string>{"o.tets", "o.tets.partial", "precious.tets", "race.bin"});
}

TEST_CASE("atomic_file: the job's files are checked by device and inode before any work",
          "[stream][atomic_file][reliability]") {
    const auto dir = test::work_dir("atomic_checks");
    const std::string in = (dir / "in.tets").string();
    test::write_file(in, "x");
    fs::create_hard_link(in, dir / "hard.tets");
    fs::create_symlink(in, dir / "soft.tets");
    REQUIRE(::mkfifo((dir / "fifo.tets").c_str(), 0600) == 0);
    fs::create_directory(dir / "sub");
    auto refused = [](const JobFiles& files, const std::string& what) {
        try {
            check_job_files(files);
            FAIL("accepted");
        } catch (const IoError& e) {
            CHECK_THAT(e.what(), Catch::Contains(what));
        }
    };
    refused({{in}, {in}}, "is the same file as the input");
    refused({{in}, {(dir / "hard.tets").string()}}, "is the same file as the input");
    refused({{in}, {(dir / "soft.tets").string()}}, "is the same file as the input");
    refused({{in}, {(dir / "." / "in.tets").string()}}, "is the same file as the input");
    refused({{in}, {(dir / "new.tets").string(), (dir / "sub" / ".." / "new.tets").string()}}, "named as two outputs");
    refused({{(dir / "fifo.tets").string()}, {}}, "is a FIFO");
    refused({{"/dev/null"}, {}}, "character device");
    refused({{in}, {"/dev/null"}}, "refusing to replace it");
    refused({{in}, {(dir / "sub").string()}}, "is a directory");
    refused({{in}, {(dir / "missing" / "x.tets").string()}}, "directory");
    refused({{in}, {""}}, "empty");
    refused({{(dir / "absent.tets").string()}, {}}, "cannot read the input");
    CHECK_NOTHROW(check_job_files({{in}, {(dir / "new.tets").string()}}));
}

TEST_CASE("atomic_file: no command overwrites its input, and refusals change nothing",
          "[stream][atomic_file][reliability][cli]") {
    const SmallJob f = small_job("atomic_cli_inputs");
    const std::string cli = test::cli();
    const std::string box_before = test::file_bytes(f.box), leaves_before = test::file_bytes(f.leaves);
    const std::set<std::string> before = listing(f.dir);
    test::write_file(f.dir / "m.mesh",
                     "MeshVersionFormatted 2\nDimension 3\nVertices\n4\n0 0 0 1\n1 0 0 1\n0 1 0 1\n"
                     "0 0 1 1\nTetrahedra\n1\n1 2 3 4 1\nEnd\n");
    const std::string mesh = (f.dir / "m.mesh").string(), mesh_before = test::file_bytes(mesh);
    const struct {
        std::string command, message;
    } cases[] = {
        {" refine " + f.box + " -o " + f.box, "the same file as the input"},
        {" refine " + f.box + " -o " + f.dir.string() + "/./box.tets", "the same file as the input"},
        {" refine " + f.box + " -o o.tets --report " + f.box, "the same file as the input"},
        {" refine " + f.box + " -o " + f.leaves + " --report " + f.leaves, "the same file as the output"},
        {" verify " + f.leaves + " --report " + f.leaves, "the same file as the input"},
        {" verify " + f.leaves + " --input " + f.box + " --report " + f.box, "the same file as the input"},
        {" export " + f.leaves + " -o l.vtu --report " + f.leaves, "the same file as the input"},
        {" import " + mesh + " -o " + mesh, "expected a name ending in .tets"},
        {" import " + mesh + " -o x.tets --report " + mesh, "the same file as the input"},
        {" refine " + f.box + " -o x.vtu", "expected a name ending in .tets"},
        {" import " + mesh + " -o x.vtu", "expected a name ending in .tets"},
        {" gen box --cells 2 -o " + f.box + " --report " + f.box, "the same file as the output"},
        {" gen box --cells 2 -o n.tets --report ./n.tets", "named as two outputs"},
        {" refine " + f.box + " -o " + f.dir.string(), "holds other files and no dataset.json: not a dataset"},
        {" refine " + f.box + " -o " + f.leaves + "/", "cannot create the dataset's directory"},
        {" info /dev/null", "character device"},
        {" grid sphere --voxel 0.05 -o g.tets", "expected a name ending in .vdb"},
    };
    for (const auto& c : cases) {
        INFO(c.command);
        const test::Run r = test::run("cd " + f.dir.string() + " && " + cli + c.command);
        CHECK(r.status != 0);
        CHECK_THAT(r.output, Catch::Contains(c.message));
        CHECK(test::file_bytes(f.box) == box_before);
        CHECK(test::file_bytes(f.leaves) == leaves_before);
        CHECK(test::file_bytes(mesh) == mesh_before);
    }
    std::set<std::string> after = before;
    after.insert("m.mesh");
    CHECK(listing(f.dir) == after);
}

TEST_CASE("atomic_file: outputs that are not regular files are refused, FIFOs are not waited on",
          "[stream][atomic_file][reliability][cli]") {
    const SmallJob f = small_job("atomic_cli_kinds");
    const std::string cli = "cd " + f.dir.string() + " && timeout 20 " + test::cli();
    REQUIRE(::mkfifo((f.dir / "fifo.tets").c_str(), 0600) == 0);
    // A device node under an output's name (making one needs root, which CI is).
    if (::mknod((f.dir / "null.tets").c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0) {
        const test::Run device = test::run(cli + " refine box.tets -o null.tets --quiet");
        CHECK(device.status == 1);
        CHECK_THAT(device.output, Catch::Contains("null.tets: the output exists and is a character device"));
        struct stat st {};
        REQUIRE(::stat((f.dir / "null.tets").c_str(), &st) == 0);
        CHECK(S_ISCHR(st.st_mode));  // still the device
    } else {
        WARN("not root: the device-node case was skipped");
    }
    for (const std::string command : {" info fifo.tets", " refine fifo.tets -o y.tets", " verify fifo.tets"}) {
        INFO(command);
        const test::Run r = test::run(cli + command);
        CHECK(r.status == 1);  // 124 would be the timeout: a hang
        CHECK_THAT(r.output, Catch::Contains("fifo.tets: the input is a FIFO"));
    }
}

TEST_CASE("atomic_file: SIGTERM, SIGINT and SIGHUP leave no file behind and exit with 128 + the signal",
          "[stream][atomic_file][reliability][cli]") {
    const auto dir = test::work_dir("atomic_signals");
    REQUIRE(test::run(test::cli() + " gen box --cells 24 -o " + (dir / "box.tets").string() + " --quiet").status == 0);
    const std::set<std::string> before = listing(dir);
    for (const int signal_number : {SIGTERM, SIGINT, SIGHUP}) {
        INFO("signal " << signal_number);
        // A refinement that takes tens of seconds, stopped once its output
        // temporary exists.
        const pid_t pid = ::fork();
        REQUIRE(pid >= 0);
        if (pid == 0) {
            ::execl(TETSTREAM_CLI, TETSTREAM_CLI, "refine", (dir / "box.tets").c_str(), "-o",
                    (dir / "leaves.tets").c_str(), "--min-length", "0.0008", "--report",
                    (dir / "report.json").c_str(), "--quiet", static_cast<char*>(nullptr));
            ::_exit(127);
        }
        bool writing = false;
        for (int i = 0; i < 400 && !writing; ++i) {
            std::this_thread::sleep_for(std::chrono::milliseconds(25));
            writing = listing(dir).size() > before.size();
        }
        CHECK(writing);
        ::kill(pid, signal_number);
        int status = 0;
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        REQUIRE(WIFEXITED(status));
        CHECK(WEXITSTATUS(status) == 128 + signal_number);
        CHECK(listing(dir) == before);
    }
}

TEST_CASE("atomic_file: --chunks is parsed strictly and three-value options take three values",
          "[stream][reliability][cli]") {
    const SmallJob f = small_job("atomic_cli_options");
    const std::string cli = "cd " + f.dir.string() + " && " + test::cli();
    for (const std::string range : {"a:b", ":", "3:", ":3", "0:-1", "1x:3", "1:3x", "1.5:3", "1:3:5", "0x2:5",
                                    "1e3:2e3", "2:1", "1:1", " 1:2", "99999999999999999999:1"}) {
        INFO("--chunks '" << range << "'");
        const test::Run r = test::run(cli + " refine box.tets -o c.tets --chunks '" + range + "' --quiet");
        CHECK(r.status != 0);
        CHECK_THAT(r.output, Catch::Contains("--chunks"));
        CHECK_FALSE(fs::exists(f.dir / "c.tets"));
    }
    CHECK(test::run(cli + " refine box.tets -o c.tets --chunks 0:1 --quiet").status == 0);
    // The commands of docs/criteria.md with three-value options.
    CHECK(test::run(cli + " refine box.tets -o s.tets --sphere-center 0.4 0.5 0.5 --min-length 0.1 --quiet").status ==
          0);
    CHECK(test::run(cli + " grid sphere --center 0.5 0.5 0.5 --radius 0.3 --voxel 0.05 -o s.vdb").status == 0);
    CHECK(test::run(cli + " grid box --min 0.2 0.2 0.2 --max 0.8 0.8 0.8 --voxel 0.05 -o b.vdb").status == 0);
    CHECK(test::run(cli + " grid platonic --faces 6 --center 0.5 0.5 0.5 --voxel 0.05 -o p.vdb").status == 0);
    const test::Run two = test::run(cli + " grid sphere --center 0.5 0.5 --voxel 0.05 -o t.vdb");
    CHECK(two.status != 0);
    CHECK_FALSE(fs::exists(f.dir / "t.vdb"));
}

TEST_CASE("atomic_file: a full disk gives a clear error from every writer and leaves nothing",
          "[stream][atomic_file][reliability][cli]") {
    const auto dir = test::work_dir("atomic_full_disk");
    const fs::path disk = dir / "disk";
    fs::create_directory(disk);
    // A 1 MiB file system (mounting one needs root, which CI is).
    if (test::run("mount -t tmpfs -o size=1m tmpfs " + disk.string()).status != 0) {
        WARN("cannot mount a tmpfs here: the full-disk cases were skipped");
        return;
    }
    const std::string cli = "cd " + disk.string() + " && " + test::cli();
    REQUIRE(test::run(cli + " gen box --cells 3 -o box.tets --quiet").status == 0);
    const std::set<std::string> before = listing(disk);
    const struct {
        std::string command, message;
    } cases[] = {
        {" refine box.tets -o leaves.tets --min-length 0.02 --quiet", "leaves.tets: write failed"},
        {" gen box --cells 40 -o big.tets --quiet", "big.tets: write failed"},
        {" grid sphere --voxel 0.004 -o g.vdb", "g.vdb: writing the grid failed"},
    };
    for (const auto& c : cases) {
        INFO(c.command);
        const test::Run r = test::run(cli + c.command);
        CHECK(r.status == 1);
        CHECK_THAT(r.output, Catch::Contains(c.message));
        CHECK(listing(disk) == before);
    }
    test::run("umount " + disk.string());
}

TEST_CASE("atomic_file: a .pvtu's pieces and index appear together or not at all",
          "[stream][atomic_file][reliability][cli]") {
    const auto dir = test::work_dir("atomic_pvtu");
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    REQUIRE(test::run(cli + " gen box --cells 4 --chunk-tets 48 -o box.tets --quiet").status == 0);
    REQUIRE(test::run(cli + " refine box.tets -o leaves.tets --min-length 0.2 --quiet").status == 0);
    // The last chunk damaged (a payload byte; its checksum no longer holds):
    // the pieces before it are written first, then the export fails.
    std::string bytes = test::file_bytes(dir / "leaves.tets");
    {
        const TetsReader r((dir / "leaves.tets").string());
        REQUIRE(r.chunk_count() > 3);
        const ChunkEntry& last = r.index().back();
        bytes[last.offset + kChunkHeaderBytes + 5] = static_cast<char>(bytes[last.offset + kChunkHeaderBytes + 5] ^ 1);
    }
    test::write_file(dir / "damaged.tets", bytes);
    const std::set<std::string> before = listing(dir);
    const test::Run bad = test::run(cli + " export damaged.tets -o p.pvtu --chunks-per-piece 1 --quiet");
    CHECK(bad.status == 1);
    CHECK_THAT(bad.output, Catch::Contains("checksum mismatch"));
    CHECK(listing(dir) == before);  // no piece, no index, no temporary
    const test::Run good = test::run(cli + " export leaves.tets -o p.pvtu --chunks-per-piece 1 --quiet");
    REQUIRE(good.status == 0);
    const TetsReader r((dir / "leaves.tets").string());
    CHECK(listing(dir).size() == before.size() + 1 + r.chunk_count());  // the index and one piece a chunk
}
