// tetstream info: describe a .tets file.
#include <cstdio>
#include <memory>

#include "cli.h"

namespace tetstream::cli {

Subcommand add_info(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand("info", "Describe a .tets file: counts, box, chunks, attributes, completeness");
    struct Info {
        std::string path;
        bool check = false;
    };
    auto o = std::make_shared<Info>();
    cmd->add_option("file", o->path, "A .tets file")->required()->check(CLI::ExistingFile);
    cmd->add_flag("--check", o->check, "Read every chunk and check its checksum (reads the whole file)");
    return {cmd, [o, &context] {
                check_files({{o->path}, {}}, context.report_path);
                std::fputs(describe(o->path, o->check).c_str(), stdout);
                return 0;
            }};
}

}  // namespace tetstream::cli
