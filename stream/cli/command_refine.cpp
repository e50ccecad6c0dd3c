// tetstream refine: every tetrahedron of a .tets file, leaves streamed to disk.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "cli.h"
#include "cli_progress.h"
#include "refine_options.h"
#include "report_json.h"

namespace tetstream::cli {
namespace {

/// Nothing split: usually a criterion or a limit meant for a mesh of
/// another size (the built-in sphere and the default --min-length assume
/// the unit box).
void warn_if_nothing_split(const RefineJobOptions& ref, const RefineJobResult& r) {
    if (r.counters.splits != 0 || r.input_tets == 0) return;
    const auto& s = r.output;
    const double extent =
        std::max({s.bbox_max[0] - s.bbox_min[0], s.bbox_max[1] - s.bbox_min[1], s.bbox_max[2] - s.bbox_min[2]});
    std::fprintf(
        stderr,
        "tetstream refine: warning: no edge was split, the leaves are the input tetrahedra; the mesh spans "
        "%.6g, --min-length is %.6g%s: check the criterion and the limits against the mesh\n",
        extent, ref.limits.min_length,
        ref.split_rules.empty() ? " and the built-in sphere is centred at --sphere-center with --sphere-radius" : "");
}

/// With the rule "marks": the rounds that made them.
void print_marks(const PreparedRefineJob::Description& job) {
    if (job.mark_rounds)
        std::printf("  derived edge marks (--split marks): %llu edges marked in %u rounds over the input, %.2f s\n",
                    static_cast<unsigned long long>(job.marked_edges), job.mark_rounds, job.mark_seconds);
}

void print_summary(const RefineJobOptions& ref, const PreparedRefineJob::Description& job, const RefineJobResult& r) {
    const RefineCounters& c = r.counters;
    std::printf("%s: %llu leaves from %llu tetrahedra (%llu chunks) in %.3f s, %.2f million leaves/s on %u threads\n",
                ref.output.c_str(), static_cast<unsigned long long>(c.leaves),
                static_cast<unsigned long long>(r.input_tets), static_cast<unsigned long long>(r.input_chunks),
                r.seconds, double(c.leaves) / r.seconds * 1e-6, r.threads);
    warn_if_nothing_split(ref, r);
    if (r.threads_requested > r.threads)
        std::printf("  %u threads requested; this machine runs %u\n", r.threads_requested, r.threads);
    const double leaves = double(std::max<std::uint64_t>(1, c.leaves));
    std::printf("  %s: %.3f criterion calls and %.3f edge decisions a leaf", traversal_name(ref.traversal),
                double(c.evaluations) / leaves, double(c.decisions) / leaves);
    if (c.depth_first_elements)
        std::printf("; %llu elements past --breadth-first-elements refined depth-first",
                    static_cast<unsigned long long>(c.depth_first_elements));
    std::printf("\n");
    if (r.inner_points.face_points || r.inner_points.inner_points)
        std::printf("  Fig. 4's points (--split inner): %llu face splits, %llu inner points\n",
                    static_cast<unsigned long long>(r.inner_points.face_points),
                    static_cast<unsigned long long>(r.inner_points.inner_points));
    print_marks(job);
    if (!ref.split_rules.empty())
        std::printf("  %.3f grid samples a leaf; grids loaded and laid out in %.2f s before the pipeline\n",
                    double(r.grid_samples) / double(std::max<std::uint64_t>(1, c.leaves)), r.prepare_seconds);
    std::printf("  %llu pieces, %.1f MB (%.1f bytes a leaf), digest %s\n",
                static_cast<unsigned long long>(r.output.chunk_count), double(r.output_bytes) * 1e-6,
                double(r.output_bytes) / double(std::max<std::uint64_t>(1, c.leaves)),
                hex_digest(r.output.digest).c_str());
}

void print_dataset_summary(const DatasetJobOptions& d, const DatasetJobResult& r) {
    const RefineJobResult& run = r.refined;
    if (d.plan_only) {
        std::printf("%s: %s %llu units, %llu still to refine", d.directory.c_str(),
                    r.planned ? "planned" : "already planned:", static_cast<unsigned long long>(r.units_total),
                    static_cast<unsigned long long>(r.units_missing));
        if (r.planned) std::printf(", in %.2f s", r.plan_seconds);
        std::printf("\n");
        return;
    }
    std::printf("%s: shard %llu/%llu, units %llu:%llu of %llu (%llu kept, %llu refined), %llu leaves, digest %s\n",
                d.directory.c_str(), static_cast<unsigned long long>(d.shard.index),
                static_cast<unsigned long long>(d.shard.count), static_cast<unsigned long long>(r.shard_units.first),
                static_cast<unsigned long long>(r.shard_units.end), static_cast<unsigned long long>(r.units_total),
                static_cast<unsigned long long>(r.units_kept), static_cast<unsigned long long>(r.units_refined),
                static_cast<unsigned long long>(r.shard_leaves), hex_digest(r.shard_digest).c_str());
    if (r.planned)
        std::printf("  planned %llu units in %.2f s (a probe refinement %u levels deep estimates each block's cost)\n",
                    static_cast<unsigned long long>(r.units_total), r.plan_seconds, kProbeLevels);
    if (r.units_kept)
        std::printf("  %llu parts already there checked in %.2f s and kept\n",
                    static_cast<unsigned long long>(r.units_kept), r.check_seconds);
    for (const std::string& why : r.replaced)
        std::printf("  refined again: %s\n", why.c_str());
    if (r.temporaries_removed)
        std::printf("  removed %llu temporaries of killed runs\n",
                    static_cast<unsigned long long>(r.temporaries_removed));
    if (r.units_refined)
        std::printf("  %llu leaves refined in %.3f s, %.2f million leaves/s on %u threads, %.1f MB\n",
                    static_cast<unsigned long long>(run.counters.leaves), run.seconds,
                    double(run.counters.leaves) / run.seconds * 1e-6, run.threads, double(run.output_bytes) * 1e-6);
    if (r.units_missing)
        std::printf("  the dataset lacks %llu of %llu units (other shards'): tetstream info %s lists them\n",
                    static_cast<unsigned long long>(r.units_missing), static_cast<unsigned long long>(r.units_total),
                    d.directory.c_str());
    else
        std::printf("  the dataset is complete: tetstream info %s\n", d.directory.c_str());
}

int run_dataset(CLI::App* cmd, RefineCommand& o, const Context& context) {
    RefineJobOptions& ref = o.job;
    if (!o.chunk_range.empty())
        throw CLI::ValidationError("--chunks", "a dataset's shards take work units, not chunk ranges: use --shard I/N");
    DatasetJobOptions d;
    d.directory = ref.output;
    d.shard = shard_option(o.shard);
    d.restart = o.restart;
    d.units = o.units;
    d.plan_only = o.plan_only;
    finish_refine_options(cmd, o, context);
    const PreparedRefineJob job = prepare_refine_job(ref);
    const DatasetJobResult r = run_dataset_job(job, d);
    print_dataset_summary(d, r);
    print_marks(job.description());
    write_report(context.report_path, dataset_report_json(ref, job.description(), d.shard.index, d.shard.count, r),
                 "refine");
    return 0;
}

int run(CLI::App* cmd, RefineCommand& o, const Context& context) {
    RefineJobOptions& ref = o.job;
    if (names_dataset(ref.output)) return run_dataset(cmd, o, context);
    if (!o.shard.empty() || o.restart || o.plan_only || cmd->count("--units"))
        throw CLI::ValidationError("--shard",
                                   "--shard, --restart, --plan-only and --units write a dataset: give -o a "
                                   "directory (a name without an extension), not a file");
    if (!o.chunk_range.empty()) {
        const auto [first, end] = parse_chunks_option(o.chunk_range);
        ref.first_chunk = first;
        ref.end_chunk = end;
    }
    require_extension(ref.output, ".tets", "refine writes .tets files (tetstream export converts them)");
    finish_refine_options(cmd, o, context);
    const PreparedRefineJob job = prepare_refine_job(ref);
    const RefineJobResult r = run_refine_job(job, ref.output, {ref.first_chunk, ref.end_chunk});
    print_summary(ref, job.description(), r);
    write_report(context.report_path, refine_report_json(ref, job.description(), r), "refine");
    return 0;
}

}  // namespace

Subcommand add_refine(CLI::App& app, Context& context) {
    CLI::App* cmd =
        app.add_subcommand("refine", "Refine every tetrahedron of a .tets file, streaming the leaves to disk");
    auto o = std::make_shared<RefineCommand>();
    add_refine_options(cmd, *o);
    context.add_common(cmd);
    return {cmd, [cmd, o, &context] { return run(cmd, *o, context); }};
}

}  // namespace tetstream::cli
