// tetstream — the out-of-core refinement job; see refine_job.h.
#include "tetstream/stream/refine_job.h"

#include "tetstream/core/printable.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <optional>

#include "tetstream/criteria/analytic_sphere.h"
#include "tetstream/criteria/field_criterion.h"
#include "tetstream/criteria/grid_inner_points.h"

#include "decimal.h"
#include "refine_stream_instances.h"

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

/// "NAME" or "NAME@GRID" for NAME "inner" (Fig. 4's points) or "marks"
/// (derived edge marks): the face and volume tests, not edge rules.
bool is_rule_named(const std::string& text, const std::string& name) {
    return text == name || text.rfind(name + "@", 0) == 0;
}
bool is_point_test_rule(const std::string& text) {
    return is_rule_named(text, "inner") || is_rule_named(text, "marks");
}

/// The levels that the rule "NAME[@GRID]" looks for: those of the
/// crossing and surface rules (on GRID, if named).
std::vector<GridLevel> point_test_levels(const std::string& rule, const GridSet& grids, const FieldPlan& plan) {
    const auto at = rule.find('@');
    const std::string grid = at == std::string::npos ? std::string() : rule.substr(at + 1);
    std::vector<GridLevel> levels;
    for (const FieldPlan::Rule& r : plan.rules) {
        const Field& field = grids.fields()[std::size_t(r.field)];
        if ((r.test == SplitTest::crossing || r.test == SplitTest::surface) && (grid.empty() || field.name == grid))
            levels.push_back({field.scalar.get(), r.value, field.voxel, nullptr});
    }
    if (levels.empty())
        throw GridError("split rule '" + printable(rule) +
                        "' finds the level of a crossing or surface rule inside faces and tetrahedra: give one" +
                        (grid.empty() ? std::string() : " on grid '" + printable(grid) + "'"));
    return levels;
}

/// The factory of the face and volume tests of the rules named `name`:
/// their levels, each sampled on a lattice a voxel apart, down to faces and
/// tetrahedra of min_length (or of the finest voxel, without one). Empty
/// without such a rule.
std::function<std::unique_ptr<InnerPointTest>()> point_test_factory(const RefineJobOptions& o, const GridSet& grids,
                                                                    const FieldPlan& plan, const std::string& name) {
    std::vector<GridLevel> levels;
    for (const std::string& rule : o.split_rules) {
        if (!is_rule_named(rule, name)) continue;
        for (const GridLevel& level : point_test_levels(rule, grids, plan))
            if (std::none_of(levels.begin(), levels.end(),
                             [&](const GridLevel& l) { return l.grid == level.grid && l.iso == level.iso; }))
                levels.push_back(level);
    }
    if (levels.empty()) return {};
    for (GridLevel& level : levels) {
        const auto same_grid = std::find_if(levels.begin(), levels.end(),
                                            [&](const GridLevel& l) { return l.grid == level.grid && l.bounds; });
        level.bounds =
            same_grid != levels.end() ? same_grid->bounds : std::make_shared<const LeafValueBounds>(*level.grid);
    }
    double least = o.limits.min_length;
    if (!(least > 0))
        for (const GridLevel& level : levels)
            least = least > 0 ? std::min(least, level.spacing) : level.spacing;
    return [levels, least] { return std::make_unique<GridInnerPoints>(levels, least); };
}

/// A sink that keeps nothing: the rounds of marks write no leaves.
struct DiscardPieces {
    void append_chunk(const ChunkData&) {}
};

/// A note on a round of marks, once the rounds have run past the progress
/// callback's quiet period.
void report_mark_round(const ProgressCallback& progress, std::chrono::steady_clock::time_point start, unsigned round,
                       std::size_t added) {
    if (!progress || seconds_since(start) < 2.0) return;
    const std::string note =
        "derived edge marks: round " + std::to_string(round) + " marked " + std::to_string(added) + " more edges";
    ProgressUpdate update;
    update.task = "refine";
    update.seconds = seconds_since(start);
    update.note = note;
    progress(update);
}

/// Derived edge marks (core/edge_marks.h): rounds over the whole input,
/// each refining with the marks so far and testing every leaf, until no
/// leaf marks an edge not yet marked. The marks are set on `field`.
void make_edge_marks(const PreparedRefineJob& job, FieldCriterion& field,
                     const std::function<std::unique_ptr<InnerPointTest>()>& test,
                     PreparedRefineJob::Description& described) {
    const auto start = std::chrono::steady_clock::now();
    const RefineJobOptions& o = job.options();
    TetsReader reader(o.input);
    StreamSettings settings = stream_settings(job);
    settings.leaf_marks = test;  // each round's pipeline reports progress as the job's own would
    // A guard: the set grows every round and is finite, so the rounds end;
    // a chain of splits below an input is at most 4L - 1 long
    // (docs/algorithm.md), and real jobs take a few rounds.
    const unsigned most_rounds = 4 * o.limits.max_level + 1;
    auto marks = std::make_shared<EdgeMarks>();
    for (unsigned round = 1;; ++round) {
        if (round > most_rounds)
            throw RefineError(o.input + ": derived edge marks still grew after " + std::to_string(most_rounds) +
                              " rounds");
        field.set_marks(marks->empty() ? nullptr : marks);
        DiscardPieces sink;
        StreamResult r = refine_stream(reader, field, sink, settings);
        described.mark_samples += r.criterion_samples;
        described.mark_rounds = round;
        // The round is over: no copy of the criterion reads the set now.
        const std::size_t added = marks->add(std::move(r.marked_edges));
        report_mark_round(o.progress, start, round, added);
        if (added == 0) break;  // the field holds this set already (or none, if it is empty)
    }
    described.marked_edges = marks->size();
    described.mark_seconds = seconds_since(start);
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
    for (const std::string& text : o.split_rules) {
        for (const char* name : {"inner", "marks"})
            if (text.rfind(std::string(name) + ":", 0) == 0)
                throw GridError("split rule '" + printable(text) + "': " + name + " takes no value (" + name +
                                "[@GRID])");
        if (!is_point_test_rule(text)) rules.push_back(parse_split_rule(text));
    }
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
    StreamSettings settings = stream_settings(job, reader);
    settings.chunks = chunks;
    settings.blocks = blocks;
    // Settings are checked before the output's temporary exists.
    detail::plan_stream(settings, WorkBlocks(reader.index()), reader.path());
    TetsWriter writer(output, job.header_for(reader));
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
    settings.inner_points = job.inner_points();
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
    r.inner_points = s.inner_points;
    r.seconds = s.seconds;
    r.prepare_seconds = job.prepare_seconds();
    return r;
}

PreparedRefineJob::PreparedRefineJob() = default;

PreparedRefineJob::AttributeLayout PreparedRefineJob::attribute_layout(const TetsReader& input) const {
    AttributeLayout layout;
    layout.names = description_.attribute_names;
    const TetsHeader& in = input.header();
    for (std::uint32_t a = 0; a < in.attribute_count; ++a) {
        const std::string& name = in.attribute_names[a];
        if (std::find(layout.names.begin(), layout.names.end(), name) != layout.names.end()) continue;  // sampled again
        layout.names.push_back(name);
        layout.carried.push_back(a);
    }
    if (layout.names.size() > kMaxVertexAttributes)
        throw SettingError(input.path() + " carries " + std::to_string(layout.carried.size()) +
                           " attributes the job does not sample, and the job samples " +
                           std::to_string(description_.attribute_names.size()) + ": a vertex holds at most " +
                           std::to_string(kMaxVertexAttributes));
    return layout;
}

TetsHeader PreparedRefineJob::header_for(const TetsReader& input) const {
    TetsHeader h = header_;
    h.tagged = input.header().tagged;
    h.tag_names = input.header().tag_names;
    h.cell_names = input.header().cell_names;
    const AttributeLayout layout = attribute_layout(input);
    h.attribute_count = static_cast<std::uint32_t>(layout.names.size());
    for (std::size_t a = 0; a < layout.names.size(); ++a)
        h.attribute_names[a] = layout.names[a];
    return h;
}

StreamSettings stream_settings(const PreparedRefineJob& job, const TetsReader& input) {
    StreamSettings settings = stream_settings(job);
    const PreparedRefineJob::AttributeLayout layout = job.attribute_layout(input);
    settings.attribute_count = static_cast<std::uint32_t>(layout.names.size());
    settings.carried_attributes = layout.carried;
    return settings;
}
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
        job.inner_points_ = point_test_factory(o, *job.grids_, *job.plan_, "inner");
        const auto marks = point_test_factory(o, *job.grids_, *job.plan_, "marks");
        if (job.inner_points_ && marks)
            throw SettingError(
                "split rules 'inner' and 'marks' are two forms of the same face and volume tests: "
                "give one");
        job.description_.grid_rules = true;
        job.description_.attribute_names = job.plan_->attribute_names;
        if (marks) {
            job.header_.attribute_count = static_cast<std::uint32_t>(job.description_.attribute_names.size());
            make_edge_marks(job, *job.field_, marks, job.description_);
        }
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
