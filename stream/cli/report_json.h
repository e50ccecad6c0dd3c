// tetstream CLI — the one place a job's report becomes JSON (--report), used
// by the subcommands and the demo alike, so a key means the same everywhere.
#pragma once

#include <nlohmann/json.hpp>

#include <string>

#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/dataset_job.h"
#include "tetstream/stream/refine_job.h"

namespace tetstream::cli {

using nlohmann::json;

/// A file's trailer: counts, box, volume, digest.
json summary_json(const TetsSummary& s);
/// A job's length and level limits ("max_length" null for none).
json limits_json(const RefineLimits& limits);

json gen_report_json(const GenBoxOptions& options, const TetsSummary& s);
json import_report_json(const ImportOptions& options, const ImportReport& r);
/// The refine job: what it was asked (the prepared job's description) and
/// what it did.
json refine_report_json(const RefineJobOptions& options, const PreparedRefineJob::Description& job,
                        const RefineJobResult& r);
/// A shard's run into a dataset: the refine report of the units it refined,
/// and the shard's share of the dataset.
json dataset_report_json(const RefineJobOptions& options, const PreparedRefineJob::Description& job,
                         std::uint64_t shard, std::uint64_t shards, const DatasetJobResult& r);
json verify_report_json(const VerifyOptions& options, const VerifyReport& r);
json export_report_json(const ExportOptions& options, const ExportReport& r);

/// Writes the report, with the command and the version, under its final
/// name only when complete (AtomicOutputFile); nothing for an empty path.
void write_report(const std::string& path, json report, const std::string& command);

}  // namespace tetstream::cli
