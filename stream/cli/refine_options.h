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

/// Adds the criterion and limit options that refine and refine-surface
/// share: --min-length, --max-length, --max-level, --shape-slack, the
/// built-in sphere's, --grid, --split, --threads, --edge-cache-bits.
void add_criterion_options(CLI::App* cmd, RefineJobOptions& ref);

/// The criterion's defaults in proportion to the input's bounding box
/// [lo, hi] where the options did not set them (--min-length 0.005 and
/// the built-in sphere, centre 0.5 and radius 0.3, are the unit box's);
/// prints them when they are not the unit box's.
void scale_criterion_defaults(CLI::App* cmd, RefineJobOptions& ref, const Vec3& lo, const Vec3& hi);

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
