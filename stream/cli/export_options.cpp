// tetstream CLI — export's options and report; see export_options.h.
#include "export_options.h"

#include <cstdio>

#include "cli_progress.h"

namespace tetstream::cli {

void add_export_options(CLI::App* cmd, ExportOptions& o) {
    cmd->add_option("file", o.input, "Input .tets file, or a dataset directory")->required()->check(CLI::ExistingPath);
    cmd->add_option("-o,--output", o.output, "Output mesh; the extension picks the format")->required();
    cmd->add_option("--chunks-per-piece", o.chunks_per_piece, ".pvtu, .vtkhdf: chunks per piece (partition)")
        ->capture_default_str()
        ->check(finite_number(0.0, false));
    add_threads_option(cmd, o.threads);
}

void finish_export_options(ExportOptions& o, const Context& context) {
    check_files({{o.input}, {o.output}}, context.report_path);
    o.progress = progress_unless(context.quiet);
}

void print_export_report(const ExportOptions& o, const ExportReport& r) {
    std::printf("%s: %llu points, %llu tetrahedra, %llu pieces (%llu points shared between chunks)\n",
                o.output.c_str(), static_cast<unsigned long long>(r.points),
                static_cast<unsigned long long>(r.tetrahedra), static_cast<unsigned long long>(r.pieces),
                static_cast<unsigned long long>(r.shared_points));
}

}  // namespace tetstream::cli
