// tetstream — command-line program. A thin layer over the library: parse,
// call the job, print a summary, write the --report JSON.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_progress.h"
#include "demo.h"
#include "grid_commands.h"
#include "selftest.h"
#include "tetstream/criteria/grid_set.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/refine_job.h"

namespace {

using nlohmann::json;

std::string hex(std::uint64_t v) {
    char s[32];
    std::snprintf(s, sizeof s, "%016llx", static_cast<unsigned long long>(v));
    return s;
}

json summary_json(const tetstream::TetsSummary& s) {
    return {{"chunks", s.chunk_count}, {"tetrahedra", s.tet_count}, {"vertex_records", s.vertex_records},
            {"volume", s.volume},      {"bbox_min", s.bbox_min},    {"bbox_max", s.bbox_max},
            {"digest", hex(s.digest)}};
}

/// Writes the report under its final name only when complete.
void write_report(const std::string& path, json report, const std::string& command) {
    if (path.empty()) return;
    report["command"] = command;
    report["version"] = TETSTREAM_VERSION;
    const std::string text = report.dump(2) + "\n";
    tetstream::AtomicOutputFile out(path);
    out.write(text.data(), text.size());
    out.commit();
}

/// "40" or "40x20x10".
std::array<std::uint32_t, 3> parse_cells(const std::string& s) {
    std::array<std::uint32_t, 3> c{};
    std::stringstream in(s);
    std::string part;
    int n = 0;
    while (std::getline(in, part, 'x')) {
        if (n == 3 || part.empty() || part.find_first_not_of("0123456789") != std::string::npos)
            throw CLI::ValidationError("--cells", "expected N or NxxNyxNz, got '" + s + "'");
        c[n++] = static_cast<std::uint32_t>(std::stoul(part));
    }
    if (n == 1)
        c[1] = c[2] = c[0];
    else if (n != 3)
        throw CLI::ValidationError("--cells", "expected N or NxxNyxNz, got '" + s + "'");
    for (auto v : c)
        if (v == 0 || v > 1000000) throw CLI::ValidationError("--cells", "cells must be in 1..1000000");
    return c;
}

/// A finite number above `low` (or at least, when `inclusive`), in the
/// message as the user wrote it: CLI11's own range checks print the largest
/// double in full and let NaN through to the job.
CLI::Validator finite_number(double low, bool inclusive) {
    return CLI::Validator(
        [=](std::string& text) -> std::string {
            char* end = nullptr;
            const double v = std::strtod(text.c_str(), &end);
            if (text.empty() || end != text.c_str() + text.size()) return "'" + text + "' is not a number";
            if (!std::isfinite(v)) return "'" + text + "' is not a finite number";
            char bound[32];
            std::snprintf(bound, sizeof bound, "%g", low);
            if (inclusive ? !(v >= low) : !(v > low))
                return "'" + text + "' must be " + (inclusive ? "at least " : "above ") + bound;
            return std::string();
        },
        inclusive ? "NUMBER >= 0" : "NUMBER > 0");
}

/// --chunks A:B through the library's strict parser, as a usage error.
std::pair<std::uint64_t, std::uint64_t> parse_chunks_option(const std::string& text) {
    try {
        const tetstream::ChunkRange r = tetstream::parse_chunk_range(text);
        return {r.first, r.end};
    } catch (const tetstream::SettingError& e) {
        throw CLI::ValidationError("--chunks", e.what());
    }
}

/// Outputs named for another format are refused rather than written in the wrong one.
void require_extension(const std::string& path, const std::string& ext, const std::string& why) {
    if (path.empty()) throw tetstream::IoError("the output file name is empty");
    if (path.size() < ext.size() || path.compare(path.size() - ext.size(), ext.size(), ext) != 0)
        throw tetstream::IoError(path + ": expected a name ending in " + ext + ": " + why);
}

/// The job's files and the report: distinct, of the right kinds, writable.
void check_files(tetstream::JobFiles files, const std::string& report) {
    if (!report.empty()) files.outputs.push_back(report);
    tetstream::check_job_files(files);
}

std::string command_line(int argc, char** argv) {
    std::string s;
    for (int i = 0; i < argc; ++i)
        s += (i ? " " : "") + std::string(argv[i]);
    return s;
}

/// The defaults the options do not set, relative to the input's bounding
/// box: --min-length 0.005 and the built-in sphere (centre 0.5, radius 0.3)
/// are the unit box's, and a mesh in other units (millimetres, a part of
/// size 200) gets them in proportion: the same refinement, not none or one
/// that fills the disk.
void scale_defaults_to_input(tetstream::RefineJobOptions& ref, bool min_length_given, bool center_given,
                             bool radius_given) {
    if (min_length_given && center_given && radius_given) return;
    const tetstream::TetsSummary h = tetstream::TetsReader(ref.input).summary();
    const double size = std::max({h.bbox_max[0] - h.bbox_min[0], h.bbox_max[1] - h.bbox_min[1],
                                  h.bbox_max[2] - h.bbox_min[2]});
    if (!(size > 0) || !std::isfinite(size)) return;
    if (!min_length_given) ref.limits.min_length = 0.005 * size;
    const bool sphere = ref.split_rules.empty();
    if (sphere && !center_given)
        for (int a = 0; a < 3; ++a)
            ref.sphere.center[a] = 0.5 * (h.bbox_min[a] + h.bbox_max[a]);
    if (sphere && !radius_given) ref.sphere.radius = 0.3 * size;
    const bool unit_box = size == 1.0 && h.bbox_min == std::array<double, 3>{0, 0, 0};
    if (unit_box) return;
    std::printf("  defaults for a mesh of size %g: --min-length %g", size, ref.limits.min_length);
    if (sphere)
        std::printf(", built-in sphere centre (%g, %g, %g) radius %g", ref.sphere.center[0], ref.sphere.center[1],
                    ref.sphere.center[2], ref.sphere.radius);
    std::printf("\n");
}

/// A grid name the rest of the tools can carry: in FILE.vdb:NAME and
/// --split ...@NAME specs (no ':' or '@'), as a .tets attribute name (31
/// bytes, and ".x" for a vec3's components), and as an XML array name;
/// "level" is export's own array.
CLI::Validator grid_name_validator() {
    return CLI::Validator(
        [](std::string& name) -> std::string {
            if (name.empty() || name.size() > 27) return "a grid name has 1 to 27 characters";
            for (const char c : name)
                if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-')
                    return "a grid name has letters, digits, '_' and '-' only";
            if (name == "level") return "'level' is the name of the leaves' level array: choose another";
            return {};
        },
        "NAME");
}

}  // namespace

int main(int argc, char** argv) {
    using namespace tetstream;
    CLI::App app{
        "tetstream: out-of-core edge-based adaptive refinement of tetrahedral meshes (Ruprecht & Mueller 1998)"};
    app.set_version_flag("--version", std::string("tetstream ") + TETSTREAM_VERSION);
    app.require_subcommand(1);
    const std::string generator = std::string("tetstream ") + TETSTREAM_VERSION + ": " + command_line(argc, argv);
    std::string report_path;
    bool quiet = false;
    auto common = [&](CLI::App* cmd) {
        cmd->add_option("--report", report_path, "Write a JSON report of what was done to this file");
        cmd->add_flag("--quiet", quiet, "No progress lines on stderr");
    };

    // gen box
    CLI::App* gen = app.add_subcommand("gen", "Generate an input mesh");
    gen->require_subcommand(1);
    CLI::App* gen_box_cmd =
        gen->add_subcommand("box", "A box [0,1]^3 of Kuhn tetrahedra (6 per cell), streamed to disk");
    GenBoxOptions box;
    std::string cells_text = "10";
    gen_box_cmd->add_option("--cells", cells_text, "Cells: N or NxxNyxNz")->capture_default_str();
    gen_box_cmd
        ->add_option("--jitter", box.jitter,
                     "Move vertices by up to this many cell sizes (boundary vertices within their face)")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 0.15));
    gen_box_cmd->add_option("--seed", box.seed, "Jitter seed")->capture_default_str();
    gen_box_cmd->add_option("--chunk-tets", box.chunk_tets, "Target tetrahedra per chunk")
        ->capture_default_str()
        ->check(CLI::Range(6ull, 1ull << 28));
    gen_box_cmd->add_option("-o,--output", box.output, "Output .tets file")->required();
    common(gen_box_cmd);

    // import
    CLI::App* import_cmd =
        app.add_subcommand("import", "Convert a Gmsh .msh (4.1, 2.2), MEDIT .mesh or VTK .vtu mesh to .tets");
    ImportOptions imp;
    import_cmd->add_option("input", imp.input, "Input mesh")->required()->check(CLI::ExistingFile);
    import_cmd->add_option("-o,--output", imp.output, "Output .tets file")->required();
    import_cmd->add_option("--chunk-tets", imp.chunk_tets, "Tetrahedra per chunk (Hilbert order)")
        ->capture_default_str()
        ->check(CLI::Range(1ull, 1ull << 28));
    common(import_cmd);

    // refine
    CLI::App* refine_cmd =
        app.add_subcommand("refine", "Refine every tetrahedron of a .tets file, streaming the leaves to disk");
    RefineJobOptions ref;
    ref.limits.min_length = 0.005;
    std::string chunk_range;
    refine_cmd->add_option("input", ref.input, "Input .tets file")->required()->check(CLI::ExistingFile);
    refine_cmd->add_option("-o,--output", ref.output, "Output .tets file (appears when complete)")->required();
    refine_cmd->add_option("--min-length", ref.limits.min_length, "Never split edges no longer than this")
        ->capture_default_str()
        ->check(finite_number(0.0, true));
    refine_cmd->add_option("--max-length", ref.limits.max_length, "Always split edges longer than this")
        ->check(finite_number(0.0, false));
    refine_cmd->add_option("--max-level", ref.limits.max_level, "Create no vertex beyond this level")
        ->capture_default_str()
        ->check(CLI::Range(0u, kLevelCeiling));
    refine_cmd
        ->add_option("--shape-slack", ref.limits.shape_slack,
                     "Shape rule: the criterion may not split an edge longer than about 2^S times the size its "
                     "endpoints have earned (docs/algorithm.md)")
        ->capture_default_str()
        ->check(CLI::Range(0u, kMaxShapeSlack));
    refine_cmd->add_option("--sphere-center", ref.sphere.center, "Built-in criterion: sphere centre x y z")
        ->capture_default_str();
    refine_cmd->add_option("--sphere-radius", ref.sphere.radius, "Built-in criterion: sphere radius")
        ->capture_default_str()
        ->check(finite_number(0.0, false));
    refine_cmd
        ->add_option("--grid", ref.grid_files, "Load grids: FILE.vdb (all its scalar and vec3 grids) or FILE.vdb:NAME")
        ->check(CLI::ExistingFile | CLI::Validator(
                                        [](std::string& s) {
                                            return s.find(".vdb:") != std::string::npos ? std::string()
                                                                                        : std::string("not a file");
                                        },
                                        "FILE.vdb[:NAME]"));
    refine_cmd->add_option("--split", ref.split_rules,
                           "Criterion NAME[:VALUE][@GRID], repeatable, OR-combined: crossing[:iso], surface[:iso], "
                           "error:TOL or error:P%, size, deform:TOL (docs/criteria.md)");
    refine_cmd->add_option("--threads", ref.threads, "Worker threads (0: all cores; at most the cores there are)")
        ->capture_default_str()
        ->check(CLI::Range(0u, 65536u));
    refine_cmd->add_option("--chunks", chunk_range, "Refine only input chunks A:B (half-open), e.g. for a cluster job");
    std::uint64_t piece_mib = 8;
    refine_cmd->add_option("--piece-mib", piece_mib, "Flush an output piece at this size")
        ->capture_default_str()
        ->check(CLI::Range(1ull, 4096ull));
    refine_cmd->add_option("--tokens-per-thread", ref.tokens_per_thread, "Chunks in flight per thread")
        ->capture_default_str()
        ->check(CLI::Range(1u, 64u));
    refine_cmd
        ->add_option("--edge-cache-bits", ref.limits.edge_cache_bits,
                     "log2 entries of each thread's edge decision cache (0: off)")
        ->capture_default_str()
        ->check(CLI::Range(0u, 24u));
    common(refine_cmd);

    // verify
    CLI::App* verify_cmd = app.add_subcommand("verify", "Check, out of core, that a .tets file is a conforming mesh");
    VerifyOptions ver;
    verify_cmd->add_option("file", ver.input, "Leaves (.tets)")->required()->check(CLI::ExistingFile);
    verify_cmd
        ->add_option("--input", ver.reference, "The .tets file they were refined from: check its boundary and volume")
        ->check(CLI::ExistingFile);
    verify_cmd->add_option("--volume-tolerance", ver.volume_tolerance, "Relative")
        ->capture_default_str()
        ->check(finite_number(0.0, true));
    std::string verify_chunks;
    verify_cmd->add_option("--chunks", verify_chunks,
                           "With --input: the input chunks A:B the leaves must cover (default: all of them)");
    common(verify_cmd);

    // export
    CLI::App* export_cmd = app.add_subcommand(
        "export", "Write a .tets file as an indexed mesh: .vtu, .pvtu, .msh (Gmsh 4.1) or .mesh (MEDIT)");
    ExportOptions exp;
    export_cmd->add_option("file", exp.input, "Input .tets file")->required()->check(CLI::ExistingFile);
    export_cmd->add_option("-o,--output", exp.output, "Output mesh; the extension picks the format")->required();
    export_cmd->add_option("--chunks-per-piece", exp.chunks_per_piece, ".pvtu: chunks per piece")
        ->capture_default_str()
        ->check(finite_number(0.0, false));
    common(export_cmd);

    // grid
    CLI::App* grid_cmd = app.add_subcommand("grid", "Make OpenVDB level sets, describe .vdb files");
    grid_cmd->require_subcommand(1);
    cli::GridMakeOptions grid_make;
    std::array<double, 3> grid_center{0.5, 0.5, 0.5}, grid_min{0.2, 0.2, 0.2}, grid_max{0.8, 0.8, 0.8};
    double grid_radius = 0.3, grid_scale = 0.3;
    int grid_faces = 12;
    std::string grid_surface, grid_info_path;
    auto grid_common = [&](CLI::App* c) {
        c->add_option("--voxel", grid_make.voxel,
                      "Voxel size (default: 0.0025 for the default shape, in proportion for another size)")
            ->check(finite_number(0.0, false));
        c->add_option("--half-width", grid_make.half_width, "Narrow band half-width in voxels")
            ->capture_default_str()
            ->check(CLI::Range(1.0, 1000.0));
        c->add_option("--name", grid_make.name, "Grid name: letters, digits, '_' and '-', at most 27 (not 'level')")
            ->capture_default_str()
            ->check(grid_name_validator());
        c->add_option("-o,--output", grid_make.output, "Output .vdb file")->required();
    };
    CLI::App* grid_sphere_cmd = grid_cmd->add_subcommand("sphere", "A sphere level set (tools::createLevelSetSphere)");
    grid_sphere_cmd->add_option("--center", grid_center, "Centre x y z")->capture_default_str();
    grid_sphere_cmd->add_option("--radius", grid_radius, "Radius")->capture_default_str()->check(finite_number(0.0, false));
    grid_common(grid_sphere_cmd);
    CLI::App* grid_box_cmd =
        grid_cmd->add_subcommand("box", "An axis-aligned box level set (tools::createLevelSetBox)");
    grid_box_cmd->add_option("--min", grid_min, "Lower corner x y z")->capture_default_str();
    grid_box_cmd->add_option("--max", grid_max, "Upper corner x y z")->capture_default_str();
    grid_common(grid_box_cmd);
    CLI::App* grid_platonic_cmd =
        grid_cmd->add_subcommand("platonic", "A platonic solid level set (tools::createLevelSetPlatonic)");
    grid_platonic_cmd->add_option("--faces", grid_faces, "4, 6, 8, 12 or 20")->capture_default_str();
    grid_platonic_cmd->add_option("--scale", grid_scale, "Size")->capture_default_str()->check(finite_number(0.0, false));
    grid_platonic_cmd->add_option("--center", grid_center, "Centre x y z")->capture_default_str();
    grid_common(grid_platonic_cmd);
    CLI::App* grid_mesh_cmd =
        grid_cmd->add_subcommand("from-mesh", "A level set of a closed surface (tools::meshToLevelSet)");
    grid_mesh_cmd->add_option("surface", grid_surface, "Surface .stl, .obj or .ply")
        ->required()
        ->check(CLI::ExistingFile);
    bool grid_allow_open = false;
    grid_mesh_cmd->add_flag("--allow-open", grid_allow_open,
                            "Make a level set of a surface that is not closed (its inside is OpenVDB's guess)");
    grid_common(grid_mesh_cmd);
    CLI::App* grid_info_cmd = grid_cmd->add_subcommand("info", "Describe the grids of a .vdb file");
    grid_info_cmd->add_option("file", grid_info_path, "A .vdb file")->required()->check(CLI::ExistingFile);

    // info
    CLI::App* info_cmd =
        app.add_subcommand("info", "Describe a .tets file: counts, box, chunks, attributes, completeness");
    std::string info_path;
    info_cmd->add_option("file", info_path, "A .tets file")->required()->check(CLI::ExistingFile);
    bool info_check = false;
    info_cmd->add_flag("--check", info_check, "Read every chunk and check its checksum (reads the whole file)");

    // demo and selftest
    cli::DemoOptions demo;
    CLI::App* demo_cmd = app.add_subcommand(
        "demo", "The main job on a built-in default: generate a box, refine it around a sphere, verify, export .vtu");
    demo_cmd->add_option("--cells", demo.cells, "Cells per axis (6 tetrahedra each)")
        ->capture_default_str()
        ->check(CLI::Range(1u, 2000u));
    demo_cmd->add_option("--jitter", demo.jitter, "Vertex jitter in cell sizes")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 0.15));
    demo_cmd->add_option("--seed", demo.seed, "Jitter seed")->capture_default_str();
    demo_cmd->add_option("--min-length", demo.min_length, "Split only edges longer than this")
        ->capture_default_str()
        ->check(finite_number(0.0, false));
    demo_cmd->add_option("--max-level", demo.max_level, "Create no vertex beyond this level")
        ->capture_default_str()
        ->check(CLI::Range(0u, kLevelCeiling));
    demo_cmd->add_option("--dir", demo.directory, "Where to write the files")->capture_default_str();
    demo_cmd->add_option("--threads", demo.threads, "Worker threads (0: all cores)")->capture_default_str();
    CLI::App* selftest_cmd = app.add_subcommand("selftest", "Check the compiled subdivision templates");

    CLI11_PARSE(app, argc, argv);
    remove_temporaries_on_signals();
    try {
        if (*gen_box_cmd) {
            box.cells = parse_cells(cells_text);
            require_extension(box.output, ".tets", "gen writes .tets files");
            check_files({{}, {box.output}}, report_path);
            box.generator = generator;
            box.progress = cli::progress_unless(quiet);
            const TetsSummary s = gen_box(box);
            std::printf("%s: %llu tetrahedra in %llu chunks, volume %.15g\n", box.output.c_str(),
                        static_cast<unsigned long long>(s.tet_count), static_cast<unsigned long long>(s.chunk_count),
                        s.volume);
            write_report(report_path, {{"output", box.output}, {"file", summary_json(s)}}, "gen box");
            return 0;
        }
        if (*import_cmd) {
            require_extension(imp.output, ".tets", "import writes .tets files");
            check_files({{imp.input}, {imp.output}}, report_path);
            imp.generator = generator;
            imp.progress = cli::progress_unless(quiet);
            const ImportReport r = import_mesh(imp);
            std::printf("%s: %llu tetrahedra, %llu vertices (%llu nodes read, %llu reoriented) in %llu chunks\n",
                        imp.output.c_str(), static_cast<unsigned long long>(r.tetrahedra),
                        static_cast<unsigned long long>(r.vertices), static_cast<unsigned long long>(r.nodes),
                        static_cast<unsigned long long>(r.reoriented),
                        static_cast<unsigned long long>(r.summary.chunk_count));
            if (r.other_cells) {
                std::fprintf(stderr, "tetstream import: %s: skipped %llu cells that are not 4-node tetrahedra:\n",
                             imp.input.c_str(), static_cast<unsigned long long>(r.other_cells));
                for (const auto& k : r.other_cell_kinds)
                    std::fprintf(stderr, "  %s\n", k.c_str());
            }
            write_report(report_path,
                         {{"input", imp.input},
                          {"output", imp.output},
                          {"nodes", r.nodes},
                          {"vertices", r.vertices},
                          {"tetrahedra", r.tetrahedra},
                          {"reoriented", r.reoriented},
                          {"skipped_cells", r.other_cells},
                          {"skipped_cell_kinds", r.other_cell_kinds},
                          {"file", summary_json(r.summary)}},
                         "import");
            return 0;
        }
        if (*refine_cmd) {
            if (!chunk_range.empty()) {
                const auto [first, end] = parse_chunks_option(chunk_range);
                ref.first_chunk = first;
                ref.end_chunk = end;
            }
            require_extension(ref.output, ".tets", "refine writes .tets files (tetstream export converts them)");
            JobFiles files{{ref.input}, {ref.output}};
            for (const std::string& g : ref.grid_files)
                files.inputs.push_back(GridSet::file_of(g));
            check_files(files, report_path);
            scale_defaults_to_input(ref, refine_cmd->count("--min-length") > 0,
                                    refine_cmd->count("--sphere-center") > 0, refine_cmd->count("--sphere-radius") > 0);
            ref.piece_bytes = piece_mib << 20;
            ref.progress = cli::progress_unless(quiet);
            ref.generator = generator;
            const RefineJobResult r = run_refine_job(ref);
            const RefineCounters& c = r.counters;
            std::printf(
                "%s: %llu leaves from %llu tetrahedra (%llu chunks) in %.3f s, %.2f million leaves/s on %u threads\n",
                ref.output.c_str(), static_cast<unsigned long long>(c.leaves),
                static_cast<unsigned long long>(r.input_tets), static_cast<unsigned long long>(r.input_chunks),
                r.seconds, double(c.leaves) / r.seconds * 1e-6, r.threads);
            if (c.splits == 0 && r.input_tets > 0) {
                // Nothing split: usually a criterion or a limit meant for a
                // mesh of another size (the built-in sphere and the default
                // --min-length assume the unit box).
                const auto& s = r.output;
                const double extent =
                    std::max({s.bbox_max[0] - s.bbox_min[0], s.bbox_max[1] - s.bbox_min[1], s.bbox_max[2] - s.bbox_min[2]});
                std::fprintf(stderr,
                             "tetstream refine: warning: no edge was split, the leaves are the input tetrahedra; the "
                             "mesh spans %.6g, --min-length is %.6g%s: check the criterion and the limits against the "
                             "mesh\n",
                             extent, ref.limits.min_length,
                             ref.split_rules.empty() ? " and the built-in sphere is centred at --sphere-center with "
                                                       "--sphere-radius"
                                                     : "");
            }
            if (r.threads_requested > r.threads)
                std::printf("  %u threads requested; this machine runs %u\n", r.threads_requested, r.threads);
            if (!ref.split_rules.empty())
                std::printf("  %.3f grid samples a leaf; grids loaded and laid out in %.2f s before the pipeline\n",
                            double(r.grid_samples) / double(std::max<std::uint64_t>(1, c.leaves)),
                            r.prepare_seconds);
            std::printf("  %llu pieces, %.1f MB (%.1f bytes a leaf), digest %s\n",
                        static_cast<unsigned long long>(r.output.chunk_count), double(r.output_bytes) * 1e-6,
                        double(r.output_bytes) / double(std::max<std::uint64_t>(1, c.leaves)),
                        hex(r.output.digest).c_str());
            // The criterion as given: the grid rules, or the built-in sphere.
            const json criterion =
                ref.split_rules.empty()
                    ? json{{"name", "analytic sphere"}, {"center", ref.sphere.center}, {"radius", ref.sphere.radius}}
                    : json{{"name", "grid"},
                           {"split", ref.split_rules},
                           {"grids", ref.grid_files},
                           {"grid_samples", r.grid_samples},
                           {"prepare_seconds", r.prepare_seconds}};
            write_report(
                report_path,
                {{"input", ref.input},
                 {"output", ref.output},
                 {"chunks", {ref.first_chunk, ref.first_chunk + r.input_chunks}},
                 {"threads", r.threads},
                 {"tokens", r.tokens},
                 {"seconds", r.seconds},
                 {"input_tetrahedra", r.input_tets},
                 {"leaves", c.leaves},
                 {"splits", c.splits},
                 {"edge_decisions", c.decisions},
                 {"criterion_calls", c.evaluations},
                 {"edge_cache_hits", c.cache_hits},
                 {"inputs_settled_whole", c.settled},
                 {"midpoints", c.midpoints},
                 {"deepest_chain", c.max_depth},
                 {"max_stack", c.max_stack},
                 {"max_pool", c.max_pool},
                 {"pieces_flushed_early", r.flushed_pieces},
                 {"output_bytes", r.output_bytes},
                 {"limits",
                  {{"min_length", ref.limits.min_length},
                   {"max_level", ref.limits.max_level},
                   {"max_length", std::isinf(ref.limits.max_length) ? json(nullptr) : json(ref.limits.max_length)}}},
                 {"criterion", criterion},
                 {"file", summary_json(r.output)}},
                "refine");
            return 0;
        }
        if (*verify_cmd) {
            check_files({ver.reference.empty() ? std::vector<std::string>{ver.input}
                                                : std::vector<std::string>{ver.input, ver.reference},
                         {}},
                        report_path);
            if (!verify_chunks.empty()) {
                if (ver.reference.empty()) throw CLI::ValidationError("--chunks", "needs --input");
                const auto [first, end] = parse_chunks_option(verify_chunks);
                ver.first_chunk = first;
                ver.end_chunk = end;
            }
            ver.progress = cli::progress_unless(quiet);
            const VerifyReport r = verify_mesh(ver);
            std::printf(
                "%s: %llu leaves, %llu interior faces, %llu boundary faces, volume %.15g, boundary area %.15g\n",
                ver.input.c_str(), static_cast<unsigned long long>(r.leaves),
                static_cast<unsigned long long>(r.interior_faces), static_cast<unsigned long long>(r.boundary_faces),
                r.volume, r.boundary_area);
            std::printf("  radius ratio: worst %.3g, 1st percentile %.3g\n", r.worst_radius_ratio, r.radius_ratio_p1);
            if (r.checked_against_reference) {
                std::printf("  input %s, chunks %llu:%llu: volume %.15g (relative difference %.2e), boundary area "
                            "%.15g\n",
                            ver.reference.c_str(), static_cast<unsigned long long>(r.covered_first),
                            static_cast<unsigned long long>(r.covered_end), r.reference_volume,
                            std::fabs(r.volume - r.reference_volume) / std::fabs(r.reference_volume),
                            r.reference_boundary_area);
                std::printf("  %llu input tetrahedra covered by leaves of exactly their volume\n",
                            static_cast<unsigned long long>(r.covered_tets));
            }
            for (const auto& e : r.errors)
                std::fprintf(stderr, "tetstream verify: %s\n", e.c_str());
            if (r.errors_total > r.errors.size())
                std::fprintf(stderr, "tetstream verify: ... and %llu more\n",
                             static_cast<unsigned long long>(r.errors_total - r.errors.size()));
            std::printf("%s\n", r.ok ? "verify: OK" : "verify: FAILED");
            write_report(report_path,
                         {{"file", ver.input},
                          {"input", ver.reference},
                          {"ok", r.ok},
                          {"errors", r.errors},
                          {"errors_total", r.errors_total},
                          {"leaves", r.leaves},
                          {"interior_faces", r.interior_faces},
                          {"boundary_faces", r.boundary_faces},
                          {"inverted", r.inverted},
                          {"worst_radius_ratio", r.worst_radius_ratio},
                          {"radius_ratio_p1", r.radius_ratio_p1},
                          {"volume", r.volume},
                          {"boundary_area", r.boundary_area},
                          {"input_volume", r.reference_volume},
                          {"input_chunks", {r.covered_first, r.covered_end}},
                          {"input_tetrahedra_covered", r.covered_tets},
                          {"input_boundary_area", r.reference_boundary_area},
                          {"peak_open_faces", r.peak_open_faces}},
                         "verify");
            return r.ok ? 0 : 1;
        }
        if (*export_cmd) {
            check_files({{exp.input}, {exp.output}}, report_path);
            exp.progress = cli::progress_unless(quiet);
            const ExportReport r = export_mesh(exp);
            std::printf("%s: %llu points, %llu tetrahedra, %llu pieces (%llu points shared between chunks)\n",
                        exp.output.c_str(), static_cast<unsigned long long>(r.points),
                        static_cast<unsigned long long>(r.tetrahedra), static_cast<unsigned long long>(r.pieces),
                        static_cast<unsigned long long>(r.shared_points));
            write_report(report_path,
                         {{"file", exp.input},
                          {"output", exp.output},
                          {"points", r.points},
                          {"tetrahedra", r.tetrahedra},
                          {"pieces", r.pieces},
                          {"shared_points", r.shared_points},
                          {"peak_boundary_map", r.peak_boundary_map}},
                         "export");
            return 0;
        }
        if (*grid_sphere_cmd || *grid_box_cmd || *grid_platonic_cmd || *grid_mesh_cmd) {
            require_extension(grid_make.output, ".vdb", "grid writes .vdb files");
            check_files({*grid_mesh_cmd ? std::vector<std::string>{grid_surface} : std::vector<std::string>{},
                         {grid_make.output}},
                        report_path);
        }
        if (*grid_info_cmd) check_files({{grid_info_path}, {}}, report_path);
        if (*info_cmd) check_files({{info_path}, {}}, report_path);
        // The default voxel is relative to the shape (0.0025 for the default
        // shapes): a shape of another size gets the same resolution.
        auto default_voxel = [&](CLI::App* c, double size, double voxels_across) {
            grid_make.voxel_given = c->count("--voxel") > 0;
            if (!grid_make.voxel_given && std::isfinite(size) && size > 0) grid_make.voxel = size / voxels_across;
        };
        if (*grid_sphere_cmd) default_voxel(grid_sphere_cmd, grid_radius, 120);
        if (*grid_box_cmd)
            default_voxel(grid_box_cmd,
                          std::min({grid_max[0] - grid_min[0], grid_max[1] - grid_min[1], grid_max[2] - grid_min[2]}),
                          240);
        if (*grid_platonic_cmd) default_voxel(grid_platonic_cmd, grid_scale, 120);
        if (*grid_mesh_cmd) grid_make.voxel_given = grid_mesh_cmd->count("--voxel") > 0;
        if (*grid_sphere_cmd) return cli::run_grid_sphere(grid_make, grid_center, grid_radius);
        if (*grid_box_cmd) return cli::run_grid_box(grid_make, grid_min, grid_max);
        if (*grid_platonic_cmd) return cli::run_grid_platonic(grid_make, grid_faces, grid_scale, grid_center);
        if (*grid_mesh_cmd) return cli::run_grid_from_mesh(grid_make, grid_surface, grid_allow_open);
        if (*grid_info_cmd) return cli::run_grid_info(grid_info_path);
        if (*info_cmd) {
            std::fputs(describe(info_path, info_check).c_str(), stdout);
            return 0;
        }
        if (*demo_cmd) return cli::run_demo(demo);
        if (*selftest_cmd) return cli::run_selftest();
    } catch (const CLI::Error& e) {
        return app.exit(e);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "tetstream: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
