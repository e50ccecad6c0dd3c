// tetstream CLI — the refine job's options, shared by `tetstream refine` and
// the MPI driver `tetstream-mpi refine` (stream/mpi/), so both take the same
// words and mean the same by them.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <string>

#include "cli.h"
#include "tetstream/stream/dataset_job.h"
#include "tetstream/stream/refine_job.h"

namespace tetstream::cli {

struct RefineCommand {
    RefineCommand() { job.limits.min_length = 0.005; }  // the unit box's; scaled to the input's size
    RefineJobOptions job;
    std::string chunk_range;
    std::uint64_t piece_mib = 8;
    std::string shard;  ///< "I/N" or "auto"; a dataset's output only
    bool restart = false;
    bool plan_only = false;
    std::uint64_t units = DatasetJobOptions{}.units;
};

/// Adds the refine options (input, -o, criterion, limits, threads, shards) to `cmd`.
void add_refine_options(CLI::App* cmd, RefineCommand& o);

/// Makes the job's options ready after parsing: the files checked (a
/// dataset's directory is checked by the dataset job), the defaults scaled
/// to the input's size (printed when they are not the unit box's), the
/// piece size, progress and generator.
void finish_refine_options(CLI::App* cmd, RefineCommand& o, const Context& context);

/// --shard I/N or auto, as a usage error naming the option.
ShardSpec shard_option(const std::string& text);

}  // namespace tetstream::cli
