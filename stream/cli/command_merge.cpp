// tetstream merge: a complete dataset's parts as one .tets file.
#include <cstdio>
#include <memory>

#include "cli.h"
#include "cli_progress.h"
#include "report_json.h"

namespace tetstream::cli {

Subcommand add_merge(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand("merge", "Copy a complete dataset's parts into one .tets file (no re-encoding)");
    auto o = std::make_shared<MergeOptions>();
    cmd->add_option("dataset", o->input, "A dataset directory")->required()->check(CLI::ExistingDirectory);
    cmd->add_option("-o,--output", o->output, "Output .tets file (appears when complete)")->required();
    context.add_common(cmd);
    return {cmd, [o, &context] {
                require_extension(o->output, ".tets", "merge writes one .tets file");
                check_files({{o->input}, {o->output}}, context.report_path);
                o->generator = context.generator;
                o->progress = progress_unless(context.quiet);
                const TetsSummary s = merge_dataset(*o);
                std::printf("%s: %llu leaves in %llu pieces from %s, digest %s\n", o->output.c_str(),
                            static_cast<unsigned long long>(s.tet_count),
                            static_cast<unsigned long long>(s.chunk_count), o->input.c_str(), hex_digest(s.digest).c_str());
                write_report(context.report_path,
                             {{"input", o->input}, {"output", o->output}, {"file", summary_json(s)}}, "merge");
                return 0;
            }};
}

}  // namespace tetstream::cli
