// tetstream CLI — the export job's options and its printed report, shared by
// `tetstream export` and the MPI driver `tetstream-mpi export` (stream/mpi/).
#pragma once

#include <CLI/CLI.hpp>

#include "cli.h"
#include "tetstream/stream/mesh_jobs.h"

namespace tetstream::cli {

/// Adds the export options (input, -o, --chunks-per-piece, threads) to `cmd`.
void add_export_options(CLI::App* cmd, ExportOptions& o);

/// Makes the options ready after parsing: the files checked, progress unless quiet.
void finish_export_options(ExportOptions& o, const Context& context);

/// The report's line on stdout.
void print_export_report(const ExportOptions& o, const ExportReport& r);

}  // namespace tetstream::cli
