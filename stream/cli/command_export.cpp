// tetstream export: a .tets file as an indexed mesh (.vtu, .pvtu, .msh, .mesh).
#include <cstdio>
#include <memory>

#include "cli.h"
#include "cli_progress.h"
#include "report_json.h"

namespace tetstream::cli {

Subcommand add_export(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand(
        "export", "Write a .tets file as an indexed mesh: .vtu, .pvtu, .msh (Gmsh 4.1) or .mesh (MEDIT)");
    auto exp = std::make_shared<ExportOptions>();
    cmd->add_option("file", exp->input, "Input .tets file, or a dataset directory")->required()->check(CLI::ExistingPath);
    cmd->add_option("-o,--output", exp->output, "Output mesh; the extension picks the format")->required();
    cmd->add_option("--chunks-per-piece", exp->chunks_per_piece, ".pvtu: chunks per piece")
        ->capture_default_str()
        ->check(finite_number(0.0, false));
    add_threads_option(cmd, exp->threads);
    context.add_common(cmd);
    return {cmd, [exp, &context] {
                check_files({{exp->input}, {exp->output}}, context.report_path);
                exp->progress = progress_unless(context.quiet);
                const ExportReport r = export_mesh(*exp);
                std::printf("%s: %llu points, %llu tetrahedra, %llu pieces (%llu points shared between chunks)\n",
                            exp->output.c_str(), static_cast<unsigned long long>(r.points),
                            static_cast<unsigned long long>(r.tetrahedra), static_cast<unsigned long long>(r.pieces),
                            static_cast<unsigned long long>(r.shared_points));
                write_report(context.report_path, export_report_json(*exp, r), "export");
                return 0;
            }};
}

}  // namespace tetstream::cli
