// tetstream — the out-of-core refinement job; see refine_job.h.
#include "tetstream/stream/refine_job.h"

#include "tetstream/core/printable.h"

#include <chrono>
#include <filesystem>
#include <optional>

#include "tetstream/criteria/analytic_sphere.h"
#include "tetstream/criteria/field_criterion.h"

#include "decimal.h"

namespace tetstream {
namespace {

/// The sampled grids' names become the leaves' attribute names, and the
/// names of export's point-data arrays: each must fit the header, be one
/// the leaves do not already use, and not be "level" (export's own array).
void check_attribute_names(const std::vector<std::string>& names) {
    for (std::size_t a = 0; a < names.size(); ++a) {
        const std::string& n = names[a];
        if (n.size() > static_cast<std::size_t>(kMaxAttributeNameBytes))
            throw GridError("grid name '" + printable(n) + "' makes an attribute name of " + std::to_string(n.size()) +
                            " bytes; a .tets attribute name holds " + std::to_string(kMaxAttributeNameBytes) +
                            ": rename the grid");
        if (n == "level")
            throw GridError("a grid named 'level' would hide the leaves' level array in an export: rename the grid");
        for (std::size_t b = 0; b < a; ++b)
            if (names[b] == n)
                throw GridError("two sampled grids are named '" + printable(n) +
                                "': their values would share one name; rename one of them");
    }
}

double seconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// The grid criterion of the options: grids loaded and checked, rules
/// planned, the criterion built (bricks, band exteriors); the two phases
/// timed into `described`.
void prepare_grid_rules(const RefineJobOptions& o, std::shared_ptr<const GridSet>& grids,
                        std::unique_ptr<FieldPlan>& plan, std::unique_ptr<FieldCriterion>& field,
                        PreparedRefineJob::Description& described) {
    const auto read_start = std::chrono::steady_clock::now();
    auto loaded = std::make_shared<GridSet>(o.grids ? *o.grids : GridSet{});
    for (const std::string& file : o.grid_files)
        loaded->load(file);
    std::vector<SplitRule> rules;
    for (const std::string& text : o.split_rules)
        rules.push_back(parse_split_rule(text));
    plan = std::make_unique<FieldPlan>(plan_fields(rules, *loaded));
    check_attribute_names(plan->attribute_names);
    grids = loaded;
    described.grid_read_seconds = seconds_since(read_start);
    const auto layout_start = std::chrono::steady_clock::now();
    field = std::make_unique<FieldCriterion>(*grids, *plan);
    described.grid_layout_seconds = seconds_since(layout_start);
}

/// The pipeline into an output file, TetsWriter the sink.
template <class Criterion>
RefineJobResult stream_into_file(const PreparedRefineJob& job, const Criterion& criterion, const std::string& output,
                                 ChunkRange chunks, BlockRange blocks) {
    const RefineJobOptions& o = job.options();
    const auto start = std::chrono::steady_clock::now();
    TetsReader reader(o.input);
    StreamSettings settings = stream_settings(job);
    settings.chunks = chunks;
    settings.blocks = blocks;
    // Settings are checked before the output's temporary exists.
    detail::plan_stream(settings, WorkBlocks(reader.index()), reader.path());
    TetsWriter writer(output, job.header());
    const StreamResult s = refine_stream(reader, criterion, writer, settings);
    RefineJobResult r = job_result(job, s);
    r.output = writer.finish(reader.chunk_count());
    r.output_bytes = std::filesystem::file_size(output);
    r.seconds = seconds_since(start);
    return r;
}

}  // namespace

StreamSettings stream_settings(const PreparedRefineJob& job) {
    const RefineJobOptions& o = job.options();
    StreamSettings settings;
    settings.threads = o.threads;
    settings.limits = o.limits;
    settings.traversal = o.traversal;
    settings.breadth_first = o.breadth_first;
    settings.attribute_count = job.header().attribute_count;
    settings.piece_bytes = o.piece_bytes;
    settings.tokens_per_thread = o.tokens_per_thread;
    settings.progress = o.progress;
    return settings;
}

RefineJobResult job_result(const PreparedRefineJob& job, const StreamResult& s) {
    RefineJobResult r;
    r.counters = s.counters;
    r.input_chunks = s.input_chunks;
    r.input_tets = s.input_tets;
    r.flushed_pieces = s.flushed_pieces;
    r.threads = s.threads;
    r.threads_requested = s.threads_requested;
    r.tokens = s.tokens;
    r.grid_samples = s.criterion_samples;
    r.seconds = s.seconds;
    r.prepare_seconds = job.prepare_seconds();
    return r;
}

PreparedRefineJob::PreparedRefineJob() = default;
PreparedRefineJob::PreparedRefineJob(PreparedRefineJob&&) noexcept = default;
PreparedRefineJob& PreparedRefineJob::operator=(PreparedRefineJob&&) noexcept = default;
PreparedRefineJob::~PreparedRefineJob() = default;

ChunkRange parse_chunk_range(const std::string& text) {
    const std::string expected = "expected A:B, a half-open range of chunk numbers (decimal, B above A), got '";
    const auto colon = text.find(':');
    auto number = [&](const std::string& part) {
        const std::optional<std::uint64_t> n = detail::parse_decimal(part);
        if (!n) throw SettingError(expected + text + "'");
        return *n;
    };
    if (colon == std::string::npos) throw SettingError(expected + text + "'");
    const ChunkRange r{number(text.substr(0, colon)), number(text.substr(colon + 1))};
    if (r.end <= r.first) throw SettingError(expected + text + "': B must be above A");
    return r;
}

PreparedRefineJob prepare_refine_job(const RefineJobOptions& o) {
    const auto start = std::chrono::steady_clock::now();
    PreparedRefineJob job;
    job.options_ = o;
    job.header_.kind = TetsKind::leaves;
    job.header_.generator = o.generator;
    job.description_.split_rules = o.split_rules;
    job.description_.grid_files = o.grid_files;
    job.description_.sphere = o.sphere;
    job.description_.limits = o.limits;
    if (o.split_rules.empty()) {
        if (!o.grid_files.empty()) throw GridError("grids given without a split rule: say which criterion reads them");
        job.sphere_ = std::make_unique<AnalyticSphereCriterion>(o.sphere.center, o.sphere.radius);
        job.description_.attribute_names = {"phi"};
    } else {
        prepare_grid_rules(o, job.grids_, job.plan_, job.field_, job.description_);
        job.description_.grid_rules = true;
        job.description_.attribute_names = job.plan_->attribute_names;
    }
    const auto& names = job.description_.attribute_names;
    job.header_.attribute_count = static_cast<std::uint32_t>(names.size());
    for (std::size_t a = 0; a < names.size(); ++a)
        job.header_.attribute_names[a] = names[a];
    job.prepare_seconds_ = seconds_since(start);
    return job;
}

RefineJobResult run_refine_job(const PreparedRefineJob& job, const std::string& output, ChunkRange chunks,
                               BlockRange blocks) {
    if (const FieldCriterion* field = job.field_criterion())
        return stream_into_file(job, *field, output, chunks, blocks);
    return stream_into_file(job, *job.sphere_criterion(), output, chunks, blocks);
}

RefineJobResult run_refine_job(const RefineJobOptions& o) {
    const PreparedRefineJob job = prepare_refine_job(o);
    return run_refine_job(job, o.output, ChunkRange{o.first_chunk, o.end_chunk});
}

}  // namespace tetstream
