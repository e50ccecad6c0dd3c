// Test helpers for the stream layer: temporary directories, running the
// command-line program and outside tools, and reading .tets files into the
// independent conformity checker of mesh_check.h.
#pragma once

#include <sys/wait.h>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <unordered_map>

#include "conformity_check.h"
#include "mesh_check.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/refine_job.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream::test {

/// The bytes of the file at `path` (empty where it cannot be read).
inline std::string file_bytes(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// `bytes` written to `path`, replacing what it held; returns the path.
inline std::string write_file(const std::filesystem::path& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
    return path.string();
}

/// A fresh directory per test case under the build tree.
inline std::filesystem::path work_dir(const std::string& name) {
    const std::filesystem::path dir = std::filesystem::path(TETSTREAM_TEST_WORK_DIR) / name;
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir;
}

struct Run {
    int status;
    std::string output;  ///< stdout and stderr
};

/// Runs a shell command, capturing its output.
inline Run run(const std::string& command) {
    std::FILE* pipe = popen(("(" + command + ") 2>&1").c_str(), "r");
    REQUIRE(pipe != nullptr);
    std::string out;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, pipe)) > 0;)
        out.append(buf, n);
    const int rc = pclose(pipe);
    return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, out};
}

/// tests/box_ball.geo meshed by gmsh (OpenCASCADE) at cell size 0.2, with
/// gmsh's `options` (format, order): a box [0, 2] x [0, 1]^2 with a ball of
/// radius 0.3 inside; regions "ball" (7) and "shell" (8), the sphere
/// between them tagged 21, the ends 22 and 23, the floor and roof 24; the
/// sides y = 0 and y = 1 untagged.
inline std::string gmsh_ball(const std::filesystem::path& dir, const std::string& options) {
    const std::string msh =
        (dir / ("ball" + std::to_string(std::hash<std::string>()(options) % 1000) + ".msh")).string();
    const Run g = run("gmsh -3 -v 1 " + std::string(TETSTREAM_SOURCE_DIR) + "/tests/box_ball.geo -clmax 0.2 -o " + msh +
                      " " + options);
    INFO(g.output);
    REQUIRE(g.status == 0);
    return msh;
}

/// The tetstream program built with the tests.
inline std::string cli() {
    return TETSTREAM_CLI;
}

/// How many files in `dir` have names that begin with `prefix` (a
/// dataset's parts: "unit-").
inline std::size_t files_named(const std::filesystem::path& dir, const std::string& prefix) {
    std::size_t n = 0;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec))
        n += e.path().filename().string().rfind(prefix, 0) == 0;
    return n;
}

/// The content digest `tetstream info` shows for a file or a dataset ("none" if it shows none).
inline std::string content_digest(const std::string& path) {
    const std::string text = run(cli() + " info " + path).output;
    const auto at = text.find("content digest ");  // (no std::regex: GCC 12's warnings under the sanitizers)
    return at == std::string::npos ? "none" : text.substr(at + 15, 16);
}

/// An input .tets file as a TetMesh with global point ids (one per key), and
/// the global index of each chunk's first tetrahedron.
struct LoadedMesh {
    TetMesh mesh;
    std::vector<std::uint64_t> chunk_first_tet;
};

inline LoadedMesh load_mesh(const std::string& path) {
    LoadedMesh m;
    TetsReader r(path);
    std::unordered_map<VertexKey, std::uint32_t, detail::KeyHash> id;
    ChunkData c;
    for (std::uint64_t k = 0; k < r.chunk_count(); ++k) {
        r.read_chunk(k, c);
        m.chunk_first_tet.push_back(m.mesh.tets.size());
        for (const TetRecord& t : c.tets) {
            std::array<std::uint32_t, 4> g;
            for (int j = 0; j < 4; ++j) {
                const Vertex& v = c.vertices[t.v[j]];
                auto [it, fresh] = id.try_emplace(v.key, static_cast<std::uint32_t>(m.mesh.points.size()));
                if (fresh) m.mesh.points.push_back(v.position);
                g[j] = it->second;
            }
            m.mesh.tets.push_back(g);
        }
    }
    return m;
}

/// The leaves of a refined file, each with the global index of its origin
/// in `input`.
inline std::vector<Leaf> load_leaves(const std::string& path, const LoadedMesh& input) {
    std::vector<Leaf> leaves;
    TetsReader r(path);
    ChunkData c;
    for (std::uint64_t k = 0; k < r.chunk_count(); ++k) {
        r.read_chunk(k, c);
        for (const TetRecord& t : c.tets)
            leaves.push_back({{c.vertices[t.v[0]], c.vertices[t.v[1]], c.vertices[t.v[2]], c.vertices[t.v[3]]},
                              static_cast<std::uint32_t>(input.chunk_first_tet.at(c.source_chunk) + t.origin)});
    }
    return leaves;
}

/// `tetstream verify` of leaves against their input (must pass), then the
/// independent checker of the core tests on the same files.
inline VerifyReport require_verified(const std::string& leaves, const std::string& input) {
    VerifyOptions o;
    o.input = leaves;
    o.reference = input;
    const VerifyReport report = verify_mesh(o);
    for (const auto& e : report.errors)
        UNSCOPED_INFO(e);
    REQUIRE(report.ok);
    const LoadedMesh loaded = load_mesh(input);
    require_conforming(check_tet_conformity(loaded.mesh, load_leaves(leaves, loaded)));
    return report;
}

/// Meshes a gmsh tutorial geometry with `gmsh -3` (extra options appended).
inline std::string gmsh_tutorial(const std::filesystem::path& dir, const std::string& name,
                                 const std::string& options) {
    const std::string doc = "/usr/share/doc/gmsh-doc/doc/gmsh/tutorial/";
    // t3 includes t1: bring both.
    for (const std::string& file : {name, std::string("t1")}) {
        const std::string geo = (dir / (file + ".geo")).string();
        if (std::filesystem::exists(doc + file + ".geo"))
            std::filesystem::copy_file(doc + file + ".geo", geo, std::filesystem::copy_options::overwrite_existing);
        else
            REQUIRE(run("gzip -dc " + doc + file + ".geo.gz > " + geo).status == 0);
    }
    const std::string geo = (dir / (name + ".geo")).string();
    const std::string msh = (dir / (name + ".msh")).string();
    const Run g = run("cd " + dir.string() + " && gmsh -3 -v 1 " + geo + " -o " + msh + " " + options);
    INFO(g.output);
    REQUIRE(g.status == 0);
    return msh;
}

/// `dir`/box.tets: a box of n^3 cells (six tetrahedra each), its inner
/// points jittered by `jitter` cells, in chunks of `chunk_tets`.
inline std::string box_file(const std::filesystem::path& dir, std::uint32_t n, double jitter, std::uint64_t chunk_tets,
                            std::uint64_t seed = GenBoxOptions{}.seed) {
    GenBoxOptions o;
    o.cells = {n, n, n};
    o.jitter = jitter;
    o.seed = seed;
    o.chunk_tets = chunk_tets;
    o.output = (dir / "box.tets").string();
    gen_box(o);
    return o.output;
}

/// A jittered 6^3 box in chunks of 60 tetrahedra, refined around the
/// default sphere to `h` on two threads in pieces of `piece_bytes`: leaves
/// in many chunks, an input chunk's leaves in several of them.
struct RefinedBox {
    std::string box, leaves;
};
inline RefinedBox refined_box(const std::filesystem::path& dir, double h, std::uint64_t seed = 3,
                              std::uint64_t piece_bytes = RefineJobOptions{}.piece_bytes) {
    GenBoxOptions g;
    g.cells = {6, 6, 6};
    g.jitter = 0.1;
    g.seed = seed;
    g.chunk_tets = 60;
    g.output = (dir / "box.tets").string();
    gen_box(g);
    RefineJobOptions o;
    o.input = g.output;
    o.output = (dir / "leaves.tets").string();
    o.limits.min_length = h;
    o.piece_bytes = piece_bytes;
    o.threads = 2;
    run_refine_job(o);
    return {g.output, o.output};
}

/// The file `in` written again to `out`, each chunk k through edit(k, chunk)
/// first (a damage the checksums do not see).
template <class Edit>
void rewrite_chunks(const std::string& in, const std::string& out, Edit&& edit) {
    TetsReader reader(in);
    TetsWriter writer(out, reader.header());
    ChunkData c;
    for (std::uint64_t k = 0; k < reader.chunk_count(); ++k) {
        reader.read_chunk(k, c);
        edit(k, c);
        writer.append_chunk(c);
    }
    writer.finish();
}

/// Each input element's cell value `value` as its leaves in `path` carry
/// it (all of them the same).
inline std::map<std::uint64_t, double> value_by_element(const std::string& path, std::size_t value) {
    std::map<std::uint64_t, double> v;
    TetsReader r(path);
    REQUIRE(r.header().cell_names.size() > value);
    ChunkData c;
    for (std::uint64_t k = 0; k < r.chunk_count(); ++k) {
        r.read_chunk(k, c);
        for (std::size_t t = 0; t < c.tets.size(); ++t) {
            const OriginTags tags = tags_of(c, t);
            const auto [it, added] = v.try_emplace(tags.element, tags.cells[value]);
            REQUIRE(it->second == tags.cells[value]);
        }
    }
    return v;
}

/// Two verify reports agree: the verdict, the errors (in order, or as
/// sets), every count and, to the bit, every sum.
inline void check_same_report(const VerifyReport& a, const VerifyReport& b, bool errors_in_order = true) {
    CHECK(a.ok == b.ok);
    if (errors_in_order) {
        CHECK(a.errors == b.errors);
    } else {
        std::vector<std::string> x = a.errors, y = b.errors;
        std::sort(x.begin(), x.end());
        std::sort(y.begin(), y.end());
        CHECK(x == y);
    }
    CHECK(a.errors_total == b.errors_total);
    CHECK(a.leaves == b.leaves);
    CHECK(a.interior_faces == b.interior_faces);
    CHECK(a.boundary_faces == b.boundary_faces);
    CHECK(a.inverted == b.inverted);
    CHECK(a.worst_radius_ratio == b.worst_radius_ratio);
    CHECK(a.radius_ratio_p1 == b.radius_ratio_p1);
    CHECK(a.volume == b.volume);                // each chunk's sum added in chunk order
    CHECK(a.boundary_area == b.boundary_area);  // the boundary summed in its own order
    CHECK(a.reference_volume == b.reference_volume);
    CHECK(a.covered_tets == b.covered_tets);
}

}  // namespace tetstream::test
