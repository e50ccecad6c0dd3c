// tetstream CLI — what every subcommand shares: the table's entry type, the
// options common to all, and the checks that turn a user's words into a
// library job's settings (with the flag named, as library messages never do).
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <utility>

#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/mesh_jobs.h"

namespace tetstream::cli {

/// Settings every subcommand may read: the generator text recorded in the
/// files it writes, and the --report and --quiet options.
struct Context {
    std::string generator;  ///< "tetstream VERSION: the command line"
    std::string report_path;
    bool quiet = false;
    /// Adds --report and --quiet to a subcommand.
    void add_common(CLI::App* command);
};

/// A subcommand in the table: its parser, and what runs when it was chosen
/// (the exit status). The options live in the closure.
struct Subcommand {
    CLI::App* parser = nullptr;
    std::function<int()> run;
};

/// Each subcommand file defines one of these (main.cpp's table).
Subcommand add_gen(CLI::App& app, Context& context);
Subcommand add_import(CLI::App& app, Context& context);
Subcommand add_refine(CLI::App& app, Context& context);
Subcommand add_refine_surface(CLI::App& app, Context& context);
Subcommand add_surface(CLI::App& app, Context& context);
Subcommand add_smooth(CLI::App& app, Context& context);
Subcommand add_verify(CLI::App& app, Context& context);
Subcommand add_export(CLI::App& app, Context& context);
Subcommand add_grid(CLI::App& app, Context& context);
Subcommand add_info(CLI::App& app, Context& context);
Subcommand add_merge(CLI::App& app, Context& context);
Subcommand add_demo(CLI::App& app, Context& context);
Subcommand add_selftest(CLI::App& app, Context& context);

/// A finite number above `low` (or at least, when `inclusive`), in the
/// message as the user wrote it: CLI11's own range checks print the largest
/// double in full and let NaN through to the job.
CLI::Validator finite_number(double low, bool inclusive);
/// Any finite number (CLI11 would take "nan" and "inf").
CLI::Validator any_finite_number();
/// --threads, the same for every command that runs a pipeline.
CLI::Option* add_threads_option(CLI::App* cmd, unsigned& threads);

/// --chunks A:B through the library's strict parser, as a usage error.
std::pair<std::uint64_t, std::uint64_t> parse_chunks_option(const std::string& text);

/// Outputs named for another format are refused rather than written in the wrong one.
void require_extension(const std::string& path, const std::string& ext, const std::string& why);

/// The job's files and the report: distinct, of the right kinds, writable.
void check_files(JobFiles files, const std::string& report);

}  // namespace tetstream::cli
