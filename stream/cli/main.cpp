// tetstream — the command-line program: a table of subcommands, each in its
// own file (command_*.cpp) over the library, and the one place errors
// become an exit status. Library code prints nothing; the subcommands print
// summaries, progress (cli_progress.h) and --report JSON (report_json.h).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <new>
#include <string>
#include <vector>

#include "cli.h"
#include "tetstream/stream/atomic_file.h"

namespace {

std::string command_line(int argc, char** argv) {
    std::string s;
    for (int i = 0; i < argc; ++i)
        s += (i ? " " : "") + std::string(argv[i]);
    return s;
}

using AddSubcommand = tetstream::cli::Subcommand (*)(CLI::App&, tetstream::cli::Context&);

constexpr AddSubcommand kSubcommands[] = {
    tetstream::cli::add_gen,  tetstream::cli::add_import, tetstream::cli::add_refine,
    tetstream::cli::add_refine_surface, tetstream::cli::add_surface, tetstream::cli::add_smooth,
    tetstream::cli::add_verify, tetstream::cli::add_export, tetstream::cli::add_grid,
    tetstream::cli::add_merge, tetstream::cli::add_info, tetstream::cli::add_demo,
    tetstream::cli::add_selftest,
};

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{
        "tetstream: out-of-core edge-based adaptive refinement of tetrahedral meshes (Ruprecht & Mueller 1998)"};
    app.set_version_flag("--version", std::string("tetstream ") + TETSTREAM_VERSION);
    app.require_subcommand(1);
    tetstream::cli::Context context;
    context.generator = std::string("tetstream ") + TETSTREAM_VERSION + ": " + command_line(argc, argv);
    std::vector<tetstream::cli::Subcommand> subcommands;
    for (const AddSubcommand add : kSubcommands)
        subcommands.push_back(add(app, context));

    CLI11_PARSE(app, argc, argv);
    tetstream::remove_temporaries_on_signals();
    try {
        for (const tetstream::cli::Subcommand& s : subcommands)
            if (*s.parser) return s.run();
    } catch (const CLI::Error& e) {
        return app.exit(e);
    } catch (const std::bad_alloc&) {
        // A memory limit (ulimit -v, a batch job's) or the machine's: the
        // outputs were never committed, so nothing is left.
        std::fprintf(stderr,
                     "tetstream: error: out of memory (import --memory-mib bounds an import's memory; "
                     "docs/guide.md, \"Memory\")\n");
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "tetstream: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
