// tetstream — a refinement job into a dataset (dataset.h): shards, resumed
// runs, and the units an MPI rank is handed.
//
//   plan_dataset     the first run over a directory: estimates each work
//                    block's cost (estimate_block_costs), cuts the blocks
//                    into units of equal cost (plan_units) and writes the
//                    manifest. Later runs read it and check that it is the
//                    same job: the input's digest and counts, the job key.
//   refine_units     refines a list of units with all the job's threads in
//                    one pipeline (refine_stream.h), each unit's leaves into
//                    its part, finished (renamed into place) as soon as its
//                    last block is done.
//   run_dataset_job  one shard's whole run: plan (or read the plan), keep
//                    every part of the shard that is already there and
//                    sound (checksums read, not trusted), refine the rest,
//                    record what was done (DIR/shard-I-of-N.json).
//
// A run killed at any point (SIGKILL, a node lost, SIGTERM at a time limit)
// leaves only complete parts under their final names; the same run again
// keeps them, removes the killed run's temporaries, and does the rest. The
// leaves, and so the dataset's digest, are those of a single run whatever
// the shards, their order, the number of ranks or threads, and the
// interruptions.
//
// The cost estimate: every input tetrahedron is refined with the job's
// criterion and limits but at most kProbeLevels levels below its corners
// (no output). A leaf that stopped above that cap costs 1; a leaf at the cap
// costs what it would make if it went on as refinement near a surface does,
// four times the leaves a level, until its longest edge reached the minimum
// length (or the level limit). It finds where the criterion acts and how
// much of each tetrahedron it acts on, at a few percent of the job's engine
// time; what limits the balance is refinement that grows otherwise below
// the cap (docs/cluster.md).
//
// Thread safety: as refine_job.h; two runs over one directory may run at
// once (other shards, or by mistake the same one: each writes its own
// temporaries, and a part is always one complete file).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "tetstream/stream/dataset.h"
#include "tetstream/stream/refine_job.h"

namespace tetstream {

/// Shard `index` of `count`, index from 0.
struct ShardSpec {
    std::uint64_t index = 0, count = 1;
};

/// Parses "I/N", decimal, 0 <= I < N. Throws SettingError.
ShardSpec parse_shard(const std::string& text);

/// The shard of a Slurm array task: I = (SLURM_ARRAY_TASK_ID -
/// SLURM_ARRAY_TASK_MIN) / SLURM_ARRAY_TASK_STEP, N = SLURM_ARRAY_TASK_COUNT.
/// Throws SettingError outside an array job, or for an array whose task
/// numbers are not MIN, MIN + STEP, ... (a list like 1,4,9).
ShardSpec shard_from_slurm_environment();

inline constexpr std::uint32_t kProbeLevels = 2;

struct DatasetJobOptions {
    std::string directory;
    ShardSpec shard;
    bool restart = false;        ///< discard what the directory holds of a dataset first
    std::uint64_t units = 1024;  ///< units of a new plan (fewer if the input has fewer blocks)
    bool plan_only = false;      ///< make (or check) the plan and stop: before an array of shards
};

struct DatasetJobResult {
    RefineJobResult refined;          ///< the units refined by this run (none: zero counts)
    std::uint64_t units_total = 0;    ///< in the plan
    UnitRange shard_units;            ///< this shard's
    std::uint64_t units_refined = 0;  ///< by this run
    std::uint64_t units_kept = 0;     ///< found complete and sound
    std::vector<std::string> replaced;  ///< parts found damaged or foreign, and refined again: why
    std::uint64_t temporaries_removed = 0;  ///< left by killed runs
    std::uint64_t shard_leaves = 0;   ///< in the shard's parts, kept ones included
    std::uint64_t shard_digest = 0;   ///< the sum of their digests
    std::uint64_t shard_cost = 0;     ///< the shard's estimated cost (units' costs summed)
    std::uint64_t plan_cost = 0;      ///< the plan's total
    bool planned = false;             ///< this run made the plan
    double plan_seconds = 0.0;        ///< estimating costs and writing the manifest
    double check_seconds = 0.0;       ///< checking the parts already there
    std::uint64_t units_missing = 0;  ///< in the whole dataset after this run (other shards' included)
};

/// The options of a prepared job that decide its leaves, as canonical text:
/// limits (exact, in hexadecimal floating point), piece size, the criterion
/// (the sphere, or the rules and the grid files' XXH3 digests).
std::string refine_job_key(const PreparedRefineJob& job);

/// Each work block's estimated cost (see above), with the job's threads.
std::vector<std::uint64_t> estimate_block_costs(const PreparedRefineJob& job, TetsReader& input);

/// The dataset's manifest: read and checked against the job and its input
/// if there is one, else planned and written (`units` units). Throws
/// SettingError for a directory that holds another job's dataset.
DatasetManifest plan_dataset(const PreparedRefineJob& job, const std::string& dir, std::uint64_t units,
                             bool* planned = nullptr);

/// Whether `dir` is a directory without a manifest that holds files other
/// than a dataset's own (and their temporaries): a directory a dataset
/// must not be written into.
bool holds_other_files(const std::string& dir);

/// Removes a dataset's files from `dir` (manifest, parts, shard records,
/// abandoned temporaries), and nothing else. Returns how many.
std::uint64_t remove_dataset_files(const std::string& dir);

/// The directory a job writes its dataset into, made ready: refused if it
/// holds other files or is the job's input, created if missing, emptied of
/// the dataset's files with `restart`. Returns the files removed. Throws
/// IoError.
std::uint64_t prepare_dataset_directory(const PreparedRefineJob& job, const std::string& dir, bool restart);

/// Whether unit u's part is there, belongs, and every chunk's checksum
/// holds. Empty: sound; else what is wrong (a missing part says so).
std::string check_part(const DatasetManifest& m, const std::string& dir, std::uint64_t unit);

/// Unit u's part as a run finds it: sound (kept), or to be refined, after
/// its killed writers' temporaries are removed; `replaced` when a part was
/// there but damaged or another job's (`fault` says how).
struct PartOnDisk {
    bool sound = false;
    bool replaced = false;
    std::string fault;
    std::uint64_t temporaries_removed = 0;
};
PartOnDisk take_stock_of_part(const DatasetManifest& m, const std::string& dir, std::uint64_t unit);

/// Refines units `units` (any order, no repeats) of the manifest into their
/// parts in `dir`, through one pipeline. Throws as run_refine_job; parts
/// finished before an error stay.
RefineJobResult refine_units(const PreparedRefineJob& job, const DatasetManifest& m, const std::string& dir,
                             std::vector<std::uint64_t> units);

/// The same with the units handed out one at a time by `next_unit` (false:
/// no more), called from the pipeline's serial input stage when it has
/// issued the previous unit's blocks: an MPI rank asks its coordinator
/// there, and its pipeline never drains between units. A unit handed out
/// twice is an error (SettingError).
RefineJobResult refine_units(const PreparedRefineJob& job, const DatasetManifest& m, const std::string& dir,
                             const std::function<bool(std::uint64_t&)>& next_unit);

/// One shard's run (see above).
DatasetJobResult run_dataset_job(const PreparedRefineJob& job, const DatasetJobOptions& options);

}  // namespace tetstream
