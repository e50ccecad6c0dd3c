// tetstream CLI — the verify job's options and its printed report, shared by
// `tetstream verify` and the MPI driver `tetstream-mpi verify` (stream/mpi/),
// so both take the same words and print the same report.
#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "cli.h"
#include "tetstream/stream/mesh_jobs.h"

namespace tetstream::cli {

struct VerifyCommand {
    VerifyOptions options;
    std::string chunks;  ///< --chunks A:B
};

/// Adds the verify options (leaves, --input, --volume-tolerance, --chunks,
/// threads) to `cmd`.
void add_verify_options(CLI::App* cmd, VerifyCommand& o);

/// Makes the options ready after parsing: the files checked, --chunks
/// parsed (a usage error without --input), progress unless quiet.
void finish_verify_options(VerifyCommand& o, const Context& context);

/// The report on stdout, its errors on stderr, the verdict last.
void print_verify_report(const VerifyOptions& options, const VerifyReport& r);

}  // namespace tetstream::cli
