// Tests of the documentation's commands: every `tetstream ...` line in a
// ```sh block of README.md and docs/*.md runs, as written, and exits 0, so
// a documented command cannot silently break (three-value options once
// did). Each file's commands run in order in one directory, with small
// stand-ins for the files the docs assume the user has (part.msh,
// huge.msh, part.tets, box.tets, fields.vdb, size.vdb, surface.stl).
//
// "As written" with three exceptions, to keep the suite fast: --cells
// above 4 runs at 4, --voxel below 0.02 at 0.02 (or at a fifth of a
// --radius below 0.1) and --min-length below 0.05 at 0.05. Syntax, option names, file kinds and extensions are the
// docs' own.
#include <openvdb/openvdb.h>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "stream_check.h"

namespace fs = std::filesystem;
using namespace tetstream;

namespace {

/// The `tetstream` lines of the ```sh blocks of a Markdown file.
std::vector<std::string> documented_commands(const fs::path& markdown) {
    std::ifstream in(markdown);
    std::vector<std::string> out;
    bool in_block = false;
    for (std::string line; std::getline(in, line);) {
        if (line.rfind("```", 0) == 0) {
            in_block = !in_block && (line == "```sh" || line == "```bash");
            continue;
        }
        if (in_block && line.rfind("tetstream ", 0) == 0) out.push_back(line.substr(0, line.find("  #")));
    }
    return out;
}

/// The command with the three size options capped (see the file comment).
/// Word by word (std::regex trips GCC 12's -Wmaybe-uninitialized under
/// the sanitizers).
std::string small(const std::string& command) {
    std::istringstream in(command);
    std::vector<std::string> words;
    for (std::string w; in >> w;)
        words.push_back(w);
    const auto number_after = [&](std::size_t i, double& v) {
        char* end = nullptr;
        v = std::strtod(words[i + 1].c_str(), &end);
        return end == words[i + 1].c_str() + words[i + 1].size();
    };
    // A small shape keeps five voxels across its radius.
    double coarsest_voxel = 0.02;
    for (std::size_t i = 0; i + 1 < words.size(); ++i) {
        double v = 0;
        if (words[i] == "--radius" && number_after(i, v)) coarsest_voxel = std::min(coarsest_voxel, v / 5);
    }
    for (std::size_t i = 0; i + 1 < words.size(); ++i) {
        const std::string& option = words[i];
        double v = 0;
        if (!number_after(i, v)) continue;
        if (option == "--cells" && v > 4) words[i + 1] = "4";
        if (option == "--voxel" && v < coarsest_voxel) words[i + 1] = std::to_string(coarsest_voxel);
        if (option == "--min-length" && v < 0.05) words[i + 1] = "0.05";
    }
    std::string out;
    for (const std::string& w : words)
        out += (out.empty() ? "" : " ") + w;
    return out;
}

template <class GridT>
typename GridT::Ptr dense(const std::string& name, typename GridT::ValueType (*f)(double, double, double)) {
    auto g = GridT::create();
    g->setTransform(openvdb::math::Transform::createLinearTransform(0.05));
    auto acc = g->getAccessor();
    for (int i = -2; i <= 22; ++i)
        for (int j = -2; j <= 22; ++j)
            for (int k = -2; k <= 22; ++k)
                acc.setValue(openvdb::Coord(i, j, k), f(i * 0.05, j * 0.05, k * 0.05));
    g->setName(name);
    return g;
}

void make_stand_ins(const fs::path& dir) {
    const std::string cli = "cd " + dir.string() + " && " + test::cli();
    REQUIRE(test::run(cli + " gen box --cells 3 -o box.tets --quiet").status == 0);
    REQUIRE(test::run(cli + " gen box --cells 3 --jitter 0.1 -o part.tets --quiet").status == 0);
    REQUIRE(test::run(cli + " export part.tets -o part.msh --quiet").status == 0);
    // A binary MSH 4.1 mesh as Gmsh writes it, for the bounded-memory import.
    REQUIRE(test::run("/usr/bin/python3 " + std::string(TETSTREAM_SOURCE_DIR) + "/tests/kuhn_msh.py 3 " +
                      (dir / "huge.msh").string())
                .status == 0);
    std::ofstream(dir / "surface.stl") << "solid t\n"
                                          "facet normal 0 0 0\nouter loop\nvertex 0.2 0.2 0.2\nvertex 0.2 0.8 0.2\n"
                                          "vertex 0.8 0.2 0.2\nendloop\nendfacet\n"
                                          "facet normal 0 0 0\nouter loop\nvertex 0.2 0.2 0.2\nvertex 0.8 0.2 0.2\n"
                                          "vertex 0.2 0.2 0.8\nendloop\nendfacet\n"
                                          "facet normal 0 0 0\nouter loop\nvertex 0.2 0.2 0.2\nvertex 0.2 0.2 0.8\n"
                                          "vertex 0.2 0.8 0.2\nendloop\nendfacet\n"
                                          "facet normal 0 0 0\nouter loop\nvertex 0.8 0.2 0.2\nvertex 0.2 0.8 0.2\n"
                                          "vertex 0.2 0.2 0.8\nendloop\nendfacet\nendsolid t\n";
    openvdb::initialize();
    openvdb::io::File(dir / "fields.vdb")
        .write({dense<openvdb::FloatGrid>("temperature", [](double x, double y, double) { return float(x * x + y); }),
                dense<openvdb::Vec3SGrid>("D", [](double x, double y, double z) {
                    return openvdb::Vec3s(float(0.01 * y), float(0.01 * z * x), 0.f);
                })});
    openvdb::io::File(dir / "size.vdb").write({dense<openvdb::FloatGrid>("h", [](double x, double, double) {
        return float(0.1 + 0.2 * x);
    })});
}

}  // namespace

TEST_CASE("docs: every command in README.md and docs/*.md runs as written", "[docs]") {
    std::vector<fs::path> files{fs::path(TETSTREAM_SOURCE_DIR) / "README.md"};
    for (const auto& entry : fs::directory_iterator(fs::path(TETSTREAM_SOURCE_DIR) / "docs"))
        if (entry.path().extension() == ".md") files.push_back(entry.path());
    std::size_t commands = 0;
    for (const fs::path& markdown : files) {
        const std::vector<std::string> lines = documented_commands(markdown);
        if (lines.empty()) continue;
        const auto dir = test::work_dir("docs_" + markdown.stem().string());
        make_stand_ins(dir);
        for (const std::string& line : lines) {
            const std::string command = small(line);
            const test::Run r = test::run("cd " + dir.string() + " && " + test::cli() + command.substr(9));
            INFO(markdown.filename().string() << ": " << line << "\nran: " << command << "\n" << r.output);
            CHECK(r.status == 0);
            ++commands;
        }
    }
    CHECK(commands >= 20);
}
