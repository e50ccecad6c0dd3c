// tetstream — command-line program. A thin main over the library.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "demo.h"
#include "selftest.h"

int main(int argc, char** argv) {
    CLI::App app{"tetstream: edge-based adaptive refinement of tetrahedral meshes (Ruprecht & Mueller 1998)"};
    app.set_version_flag("--version", std::string("tetstream ") + TETSTREAM_VERSION);
    app.require_subcommand(1);

    tetstream::cli::DemoOptions demo;
    CLI::App* demo_cmd = app.add_subcommand(
        "demo", "Refine a built-in jittered Kuhn box around a built-in sphere; print leaves, volume and throughput");
    demo_cmd->add_option("--cells", demo.cells, "Cells per axis (6 tetrahedra each)")
        ->capture_default_str()
        ->check(CLI::Range(1u, 2000u));
    demo_cmd->add_option("--jitter", demo.jitter, "Vertex jitter in cell sizes")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 0.15));
    demo_cmd->add_option("--seed", demo.seed, "Jitter seed")->capture_default_str();
    demo_cmd->add_option("--min-length", demo.min_length, "Split only edges longer than this")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    demo_cmd->add_option("--max-level", demo.max_level, "Create no vertex beyond this level")
        ->capture_default_str()
        ->check(CLI::Range(0u, 2048u));

    CLI::App* selftest_cmd = app.add_subcommand("selftest", "Check the compiled subdivision templates");

    CLI11_PARSE(app, argc, argv);
    try {
        if (*demo_cmd) return tetstream::cli::run_demo(demo);
        if (*selftest_cmd) return tetstream::cli::run_selftest();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "tetstream: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
