// tetstream info: describe a .tets file, or a dataset directory.
#include <cstdio>
#include <memory>

#include "cli.h"
#include "tetstream/stream/dataset.h"

namespace tetstream::cli {
namespace {

/// A dataset's parts: what is there, what is not. False if incomplete.
bool print_dataset_status(const std::string& dir) {
    const DatasetStatus s = dataset_status(dir);
    const DatasetManifest& m = s.manifest;
    std::printf("%s: tetstream dataset %s of %llu units over %s (%llu tetrahedra, %llu chunks, input digest %s)\n",
                dir.c_str(), hex_digest(m.id).c_str(), static_cast<unsigned long long>(m.units.size()), m.input.c_str(),
                static_cast<unsigned long long>(m.input_tets), static_cast<unsigned long long>(m.input_chunks),
                hex_digest(m.input_digest).c_str());
    std::printf("  job            %s\n", m.job_key.c_str());
    std::printf("  parts          %llu of %llu, %llu leaves, %.1f MB\n", static_cast<unsigned long long>(s.present),
                static_cast<unsigned long long>(m.units.size()), static_cast<unsigned long long>(s.leaves),
                double(s.bytes) * 1e-6);
    if (!s.missing.empty())
        std::printf("  missing        %llu units: %s\n", static_cast<unsigned long long>(s.missing.size()),
                    unit_list(s.missing).c_str());
    for (const auto& [unit, why] : s.faulty)
        std::printf("  unit %llu is not sound: %s\n", static_cast<unsigned long long>(unit), why.c_str());
    return s.complete();
}

}  // namespace

Subcommand add_info(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand(
        "info", "Describe a .tets file or a dataset: counts, box, chunks, attributes, completeness");
    struct Info {
        std::string path;
        bool check = false;
    };
    auto o = std::make_shared<Info>();
    cmd->add_option("file", o->path, "A .tets file or a dataset directory")->required()->check(CLI::ExistingPath);
    cmd->add_flag("--check", o->check, "Read every chunk and check its checksum (reads the whole file)");
    return {cmd, [o, &context] {
                check_files({{o->path}, {}}, context.report_path);
                if (names_dataset(o->path) && !print_dataset_status(o->path)) {
                    std::fprintf(stderr, "tetstream info: %s is an incomplete dataset\n", o->path.c_str());
                    return 1;
                }
                std::fputs(describe(o->path, o->check).c_str(), stdout);
                return 0;
            }};
}

}  // namespace tetstream::cli
