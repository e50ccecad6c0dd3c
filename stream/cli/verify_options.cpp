// tetstream CLI — verify's options and report; see verify_options.h.
#include "verify_options.h"

#include <cmath>
#include <cstdio>

#include "cli_progress.h"

namespace tetstream::cli {

void add_verify_options(CLI::App* cmd, VerifyCommand& o) {
    VerifyOptions& ver = o.options;
    cmd->add_option("file", ver.input, "Leaves: a .tets file or a dataset directory")->required()->check(CLI::ExistingPath);
    cmd->add_option("--input", ver.reference, "The .tets file they were refined from: check its boundary and volume")
        ->check(CLI::ExistingFile);
    cmd->add_option("--volume-tolerance", ver.volume_tolerance, "Relative")
        ->capture_default_str()
        ->check(finite_number(0.0, true));
    cmd->add_option("--chunks", o.chunks, "With --input: the input chunks A:B the leaves must cover (default: all of them)");
    add_threads_option(cmd, ver.threads);
}

void finish_verify_options(VerifyCommand& o, const Context& context) {
    VerifyOptions& options = o.options;
    check_files({options.reference.empty() ? std::vector<std::string>{options.input}
                                            : std::vector<std::string>{options.input, options.reference},
                 {}},
                context.report_path);
    if (!o.chunks.empty()) {
        if (options.reference.empty()) throw CLI::ValidationError("--chunks", "needs --input");
        const auto [first, end] = parse_chunks_option(o.chunks);
        options.first_chunk = first;
        options.end_chunk = end;
    }
    options.progress = progress_unless(context.quiet);
}

void print_verify_report(const VerifyOptions& ver, const VerifyReport& r) {
    std::printf("%s: %llu leaves, %llu interior faces, %llu boundary faces, volume %.15g, boundary area %.15g\n",
                ver.input.c_str(), static_cast<unsigned long long>(r.leaves),
                static_cast<unsigned long long>(r.interior_faces), static_cast<unsigned long long>(r.boundary_faces),
                r.volume, r.boundary_area);
    std::printf("  radius ratio: worst %.3g, 1st percentile %.3g\n", r.worst_radius_ratio, r.radius_ratio_p1);
    if (r.checked_against_reference) {
        std::printf("  input %s, chunks %llu:%llu: volume %.15g (relative difference %.2e), boundary area %.15g\n",
                    ver.reference.c_str(), static_cast<unsigned long long>(r.covered_first),
                    static_cast<unsigned long long>(r.covered_end), r.reference_volume,
                    std::fabs(r.volume - r.reference_volume) / std::fabs(r.reference_volume),
                    r.reference_boundary_area);
        std::printf("  %llu input tetrahedra covered by leaves of exactly their volume\n",
                    static_cast<unsigned long long>(r.covered_tets));
    }
    for (const auto& e : r.errors)
        std::fprintf(stderr, "tetstream verify: %s\n", e.c_str());
    if (r.errors_total > r.errors.size())
        std::fprintf(stderr, "tetstream verify: ... and %llu more\n",
                     static_cast<unsigned long long>(r.errors_total - r.errors.size()));
    std::printf("%s\n", r.ok ? "verify: OK" : "verify: FAILED");
}

}  // namespace tetstream::cli
