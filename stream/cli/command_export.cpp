// tetstream export: a .tets file as an indexed mesh (.vtu, .pvtu, .vtkhdf, .msh, .mesh).
#include <memory>

#include "cli.h"
#include "export_options.h"
#include "report_json.h"

namespace tetstream::cli {

Subcommand add_export(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand(
        "export", "Write a .tets file as an indexed mesh: .vtu, .pvtu, .vtkhdf, .msh (Gmsh 4.1) or .mesh (MEDIT)");
    auto exp = std::make_shared<ExportOptions>();
    add_export_options(cmd, *exp);
    context.add_common(cmd);
    return {cmd, [exp, &context] {
                finish_export_options(*exp, context);
                const ExportReport r = export_mesh(*exp);
                print_export_report(*exp, r);
                write_report(context.report_path, export_report_json(*exp, r), "export");
                return 0;
            }};
}

}  // namespace tetstream::cli
