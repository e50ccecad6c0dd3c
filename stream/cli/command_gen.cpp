// tetstream gen box: a box of Kuhn tetrahedra, streamed to disk.
#include <cstdio>
#include <memory>
#include <sstream>

#include "cli.h"
#include "cli_progress.h"
#include "report_json.h"

namespace tetstream::cli {
namespace {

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

}  // namespace

Subcommand add_gen(CLI::App& app, Context& context) {
    CLI::App* gen = app.add_subcommand("gen", "Generate an input mesh");
    gen->require_subcommand(1);
    CLI::App* box_cmd = gen->add_subcommand("box", "A box [0,1]^3 of Kuhn tetrahedra (6 per cell), streamed to disk");
    auto box = std::make_shared<GenBoxOptions>();
    auto cells = std::make_shared<std::string>("10");
    box_cmd->add_option("--cells", *cells, "Cells: N or NxxNyxNz")->capture_default_str();
    box_cmd
        ->add_option("--jitter", box->jitter,
                     "Move vertices by up to this many cell sizes (boundary vertices within their face)")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 0.15));
    box_cmd->add_option("--seed", box->seed, "Jitter seed")->capture_default_str();
    box_cmd->add_option("--chunk-tets", box->chunk_tets, "Target tetrahedra per chunk")
        ->capture_default_str()
        ->check(CLI::Range(6ull, 1ull << 28));
    box_cmd->add_option("-o,--output", box->output, "Output .tets file")->required();
    context.add_common(box_cmd);
    return {gen, [box, cells, &context] {
                box->cells = parse_cells(*cells);
                require_extension(box->output, ".tets", "gen writes .tets files");
                check_files({{}, {box->output}}, context.report_path);
                box->generator = context.generator;
                box->progress = progress_unless(context.quiet);
                const TetsSummary s = gen_box(*box);
                std::printf("%s: %llu tetrahedra in %llu chunks, volume %.15g\n", box->output.c_str(),
                            static_cast<unsigned long long>(s.tet_count),
                            static_cast<unsigned long long>(s.chunk_count), s.volume);
                write_report(context.report_path, gen_report_json(*box, s), "gen box");
                return 0;
            }};
}

}  // namespace tetstream::cli
