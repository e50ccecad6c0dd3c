// tetstream demo and selftest: the main job on a built-in default, and the
// check of the compiled templates; the work is in demo.cpp and selftest.cpp.
#include <filesystem>
#include <memory>

#include "cli.h"
#include "demo.h"
#include "selftest.h"
#include "tetstream/core/refine.h"

namespace tetstream::cli {

Subcommand add_demo(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand(
        "demo", "The main job on a built-in default: generate a box, refine it around a sphere, verify, export .vtu");
    auto demo = std::make_shared<DemoOptions>();
    cmd->add_option("--cells", demo->cells, "Cells per axis (6 tetrahedra each)")
        ->capture_default_str()
        ->check(CLI::Range(1u, 2000u));
    cmd->add_option("--jitter", demo->jitter, "Vertex jitter in cell sizes")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 0.15));
    cmd->add_option("--seed", demo->seed, "Jitter seed")->capture_default_str();
    cmd->add_option("--min-length", demo->min_length, "Split only edges longer than this")
        ->capture_default_str()
        ->check(finite_number(0.0, false));
    cmd->add_option("--max-level", demo->max_level, "Create no vertex beyond this level")
        ->capture_default_str()
        ->check(CLI::Range(0u, kLevelCeiling));
    cmd->add_option("--dir", demo->directory, "Where to write the files")->capture_default_str();
    cmd->add_option("--threads", demo->threads, "Worker threads (0: all cores)")->capture_default_str();
    cmd->add_option("--report", context.report_path,
                    "Write a JSON report of each step (the reports of gen, refine, verify and export)");
    return {cmd, [demo, &context] {
                demo->report = context.report_path;
                // The report is never one of the demo's own files.
                const std::string& d = demo->directory;
                if (!demo->report.empty()) {
                    std::filesystem::create_directories(d);  // run_demo makes it too
                    check_files({{}, {d + "/box.tets", d + "/leaves.tets", d + "/leaves.vtu"}}, demo->report);
                }
                return run_demo(*demo);
            }};
}

Subcommand add_selftest(CLI::App& app, Context&) {
    CLI::App* cmd = app.add_subcommand("selftest", "Check the compiled subdivision templates");
    return {cmd, [] { return run_selftest(); }};
}

}  // namespace tetstream::cli
