// tetstream CLI — what every subcommand shares; see cli.h.
#include "cli.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "tetstream/stream/refine_job.h"

namespace tetstream::cli {

void Context::add_common(CLI::App* command) {
    command->add_option("--report", report_path, "Write a JSON report of what was done to this file");
    command->add_flag("--quiet", quiet, "No progress lines on stderr");
}

CLI::Validator finite_number(double low, bool inclusive) {
    return CLI::Validator(
        [=](std::string& text) -> std::string {
            char* end = nullptr;
            const double v = std::strtod(text.c_str(), &end);
            if (text.empty() || end != text.c_str() + text.size()) return "'" + text + "' is not a number";
            if (!std::isfinite(v)) return "'" + text + "' is not a finite number";
            char bound[32];
            std::snprintf(bound, sizeof bound, "%g", low);
            if (inclusive ? !(v >= low) : !(v > low))
                return "'" + text + "' must be " + (inclusive ? "at least " : "above ") + bound;
            return std::string();
        },
        inclusive ? "NUMBER >= 0" : "NUMBER > 0");
}

CLI::Validator any_finite_number() {
    return CLI::Validator(
        [](std::string& text) -> std::string {
            char* end = nullptr;
            const double v = std::strtod(text.c_str(), &end);
            if (text.empty() || end != text.c_str() + text.size()) return "'" + text + "' is not a number";
            if (!std::isfinite(v)) return "'" + text + "' is not a finite number";
            return std::string();
        },
        "NUMBER");
}

CLI::Option* add_threads_option(CLI::App* cmd, unsigned& threads) {
    return cmd->add_option("--threads", threads, "Worker threads (0: all cores; at most the cores there are)")
        ->capture_default_str()
        ->check(CLI::Range(0u, 65536u));
}

std::pair<std::uint64_t, std::uint64_t> parse_chunks_option(const std::string& text) {
    try {
        const ChunkRange r = parse_chunk_range(text);
        return {r.first, r.end};
    } catch (const SettingError& e) {
        throw CLI::ValidationError("--chunks", e.what());
    }
}

void require_extension(const std::string& path, const std::string& ext, const std::string& why) {
    if (path.empty()) throw IoError("the output file name is empty");
    if (path.size() < ext.size() || path.compare(path.size() - ext.size(), ext.size(), ext) != 0)
        throw IoError(path + ": expected a name ending in " + ext + ": " + why);
}

void check_files(JobFiles files, const std::string& report) {
    if (!report.empty()) files.outputs.push_back(report);
    check_job_files(files);
}

}  // namespace tetstream::cli
