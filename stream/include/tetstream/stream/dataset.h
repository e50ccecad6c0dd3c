// tetstream — a dataset: one refinement's leaves as a directory of parts.
//
// A job over a large input is cut into work units: contiguous ranges of work
// blocks (work_blocks.h) of about equal estimated cost. The leaves of unit u
// are an ordinary leaves file, DIR/unit-NNNNNN.tets (a part), written
// atomically (atomic_file.h) by whichever process refined the unit: a shard
// of a Slurm array, an MPI rank, a rerun. DIR/dataset.json, the manifest,
// says what the job is: the input's identity (content digest and counts),
// the options that decide the leaves (the job key, refine_job.h), and the
// units; its id (XXH3 of that content) is written into every part's header
// (generator field: "tetstream dataset ID unit U ..."), so a part of another
// job, of another plan or of another input is recognised as foreign.
//
// Because a piece depends on its block alone (work_blocks.h), the parts hold
// exactly the pieces of a single run of the same job, disjointly: read in
// unit order they are that run's file in canonical order, with its leaf
// count and content digest. TetsReader opens a dataset directory wherever
// it opens a file (tets_file.h) after checking every part belongs (same id,
// each piece inside its unit) and none is missing; dataset_status() says
// what is there and what is not, for a dataset still being made.
//
// docs/format.md ("Datasets") specifies the manifest and the part names.
//
// Thread safety: the functions here share no state; a manifest is plain data.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tetstream/stream/tets_file.h"
#include "tetstream/stream/work_blocks.h"

namespace tetstream {

/// Work blocks [first_block, end_block) of the input, and their estimated
/// cost (in the estimate's own unit: only ratios mean anything).
struct DatasetUnit {
    std::uint64_t first_block = 0, end_block = 0;
    std::uint64_t cost = 0;
};

struct DatasetManifest {
    std::string input;  ///< the input's path when the dataset was made (informative)
    std::uint64_t input_digest = 0, input_tets = 0, input_chunks = 0, input_blocks = 0;
    std::string job_key;  ///< the options that decide the leaves, canonical
    std::vector<DatasetUnit> units;
    /// Block numbers of each input chunk's first block, chunk_count + 1
    /// entries: a piece (source chunk, sequence) is of block
    /// chunk_first_block[source] + (sequence >> 32).
    std::vector<std::uint64_t> chunk_first_block;
    std::uint64_t id = 0;  ///< XXH3 of the content above (set by make_manifest / read_manifest)
};

/// The manifest of a job over `input` (an open reader) with `units`.
DatasetManifest make_manifest(const TetsReader& input, std::string job_key, std::vector<DatasetUnit> units);

inline constexpr const char* kManifestName = "dataset.json";
inline constexpr std::uint64_t kMaxDatasetUnits = 999999;

/// DIR/dataset.json, DIR/unit-000017.tets, DIR/shard-0003-of-0007.json.
std::string manifest_path(const std::string& dir);
std::string part_path(const std::string& dir, std::uint64_t unit);
std::string shard_record_path(const std::string& dir, std::uint64_t shard, std::uint64_t shards);
/// Whether `path` names a dataset: a directory (existing or not) rather
/// than a .tets file: a name that does not end in ".tets".
bool names_dataset(const std::string& path);

/// Writes the manifest atomically. Throws IoError.
void write_manifest(const std::string& dir, const DatasetManifest& m);
/// Reads and checks it (its checksum, its units against its blocks).
/// Throws FormatError naming the file and the fault, IoError if absent.
DatasetManifest read_manifest(const std::string& dir);

/// Cuts the blocks, each with its estimated cost, into at most `units`
/// contiguous units of about equal cost (a block is never cut: a block
/// costlier than a unit's share is a unit by itself).
std::vector<DatasetUnit> plan_units(const std::vector<std::uint64_t>& block_costs, std::uint64_t units);

/// The units [first, end) that shard `shard` of `shards` refines: the
/// shards' shares of the total estimated cost are equal up to one unit.
struct UnitRange {
    std::uint64_t first = 0, end = 0;
};
UnitRange shard_units(const std::vector<DatasetUnit>& units, std::uint64_t shard, std::uint64_t shards);

/// The generator text of unit u's part: "tetstream dataset ID unit U" and,
/// as room allows, " | " and `generator`.
std::string part_generator(const DatasetManifest& m, std::uint64_t unit, const std::string& generator);

/// Checks that an open part belongs to unit u of the manifest: kind leaves,
/// its generator's id and unit, its source chunk count, every piece inside
/// the unit's blocks. Returns what is wrong, empty if nothing is.
std::string part_fault(const DatasetManifest& m, std::uint64_t unit, const TetsReader& part);

/// What a dataset directory holds.
struct DatasetStatus {
    DatasetManifest manifest;
    std::vector<std::uint64_t> missing;  ///< units without a part
    std::vector<std::pair<std::uint64_t, std::string>> faulty;  ///< units whose part is damaged or foreign, and why
    std::uint64_t present = 0;
    std::uint64_t leaves = 0;  ///< in the parts present and sound
    std::uint64_t bytes = 0;
    bool complete() const { return missing.empty() && faulty.empty(); }
};

/// Reads the manifest and opens every part (header, index and trailer
/// checked, not the chunks). Throws FormatError / IoError for the manifest.
DatasetStatus dataset_status(const std::string& dir);

/// "3, 7-9, 12": units, ranges compressed, at most `most` items then "...".
std::string unit_list(const std::vector<std::uint64_t>& units, std::size_t most = 12);

}  // namespace tetstream
