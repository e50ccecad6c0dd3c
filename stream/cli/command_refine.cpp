// tetstream refine: every tetrahedron of a .tets file, leaves streamed to disk.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "cli.h"
#include "cli_progress.h"
#include "report_json.h"
#include "tetstream/criteria/grid_set.h"
#include "tetstream/stream/dataset_job.h"
#include "tetstream/stream/refine_job.h"

namespace tetstream::cli {
namespace {

/// The defaults the options do not set, relative to the input's bounding
/// box: --min-length 0.005 and the built-in sphere (centre 0.5, radius 0.3)
/// are the unit box's, and a mesh in other units (millimetres, a part of
/// size 200) gets them in proportion: the same refinement, not none or one
/// that fills the disk.
void scale_defaults_to_input(RefineJobOptions& ref, bool min_length_given, bool center_given, bool radius_given) {
    if (min_length_given && center_given && radius_given) return;
    const TetsSummary h = TetsReader(ref.input).summary();
    const double size = std::max({h.bbox_max[0] - h.bbox_min[0], h.bbox_max[1] - h.bbox_min[1],
                                  h.bbox_max[2] - h.bbox_min[2]});
    if (!(size > 0) || !std::isfinite(size)) return;
    if (!min_length_given) ref.limits.min_length = 0.005 * size;
    const bool sphere = ref.split_rules.empty();
    if (sphere && !center_given)
        for (int a = 0; a < 3; ++a)
            ref.sphere.center[a] = 0.5 * (h.bbox_min[a] + h.bbox_max[a]);
    if (sphere && !radius_given) ref.sphere.radius = 0.3 * size;
    const bool unit_box = size == 1.0 && h.bbox_min == std::array<double, 3>{0, 0, 0};
    if (unit_box) return;
    std::printf("  defaults for a mesh of size %g: --min-length %g", size, ref.limits.min_length);
    if (sphere)
        std::printf(", built-in sphere centre (%g, %g, %g) radius %g", ref.sphere.center[0], ref.sphere.center[1],
                    ref.sphere.center[2], ref.sphere.radius);
    std::printf("\n");
}

/// Nothing split: usually a criterion or a limit meant for a mesh of
/// another size (the built-in sphere and the default --min-length assume
/// the unit box).
void warn_if_nothing_split(const RefineJobOptions& ref, const RefineJobResult& r) {
    if (r.counters.splits != 0 || r.input_tets == 0) return;
    const auto& s = r.output;
    const double extent =
        std::max({s.bbox_max[0] - s.bbox_min[0], s.bbox_max[1] - s.bbox_min[1], s.bbox_max[2] - s.bbox_min[2]});
    std::fprintf(stderr,
                 "tetstream refine: warning: no edge was split, the leaves are the input tetrahedra; the mesh spans "
                 "%.6g, --min-length is %.6g%s: check the criterion and the limits against the mesh\n",
                 extent, ref.limits.min_length,
                 ref.split_rules.empty() ? " and the built-in sphere is centred at --sphere-center with --sphere-radius"
                                         : "");
}

void print_summary(const RefineJobOptions& ref, const RefineJobResult& r) {
    const RefineCounters& c = r.counters;
    std::printf("%s: %llu leaves from %llu tetrahedra (%llu chunks) in %.3f s, %.2f million leaves/s on %u threads\n",
                ref.output.c_str(), static_cast<unsigned long long>(c.leaves),
                static_cast<unsigned long long>(r.input_tets), static_cast<unsigned long long>(r.input_chunks),
                r.seconds, double(c.leaves) / r.seconds * 1e-6, r.threads);
    warn_if_nothing_split(ref, r);
    if (r.threads_requested > r.threads)
        std::printf("  %u threads requested; this machine runs %u\n", r.threads_requested, r.threads);
    if (!ref.split_rules.empty())
        std::printf("  %.3f grid samples a leaf; grids loaded and laid out in %.2f s before the pipeline\n",
                    double(r.grid_samples) / double(std::max<std::uint64_t>(1, c.leaves)), r.prepare_seconds);
    std::printf("  %llu pieces, %.1f MB (%.1f bytes a leaf), digest %s\n",
                static_cast<unsigned long long>(r.output.chunk_count), double(r.output_bytes) * 1e-6,
                double(r.output_bytes) / double(std::max<std::uint64_t>(1, c.leaves)), hex(r.output.digest).c_str());
}

struct RefineCommand {
    RefineJobOptions job;
    std::string chunk_range;
    std::uint64_t piece_mib = 8;
    std::string shard;  ///< "I/N" or "auto"; a dataset's output only
    bool restart = false;
    std::uint64_t units = DatasetJobOptions{}.units;
};

ShardSpec shard_option(const std::string& text) {
    try {
        if (text.empty()) return {};
        if (text == "auto") return shard_from_slurm_environment();
        return parse_shard(text);
    } catch (const SettingError& e) {
        throw CLI::ValidationError("--shard", e.what());
    }
}

void print_dataset_summary(const DatasetJobOptions& d, const DatasetJobResult& r) {
    const RefineJobResult& run = r.refined;
    std::printf("%s: shard %llu/%llu, units %llu:%llu of %llu (%llu kept, %llu refined), %llu leaves, digest %s\n",
                d.directory.c_str(), static_cast<unsigned long long>(d.shard.index),
                static_cast<unsigned long long>(d.shard.count), static_cast<unsigned long long>(r.shard_units.first),
                static_cast<unsigned long long>(r.shard_units.end), static_cast<unsigned long long>(r.units_total),
                static_cast<unsigned long long>(r.units_kept), static_cast<unsigned long long>(r.units_refined),
                static_cast<unsigned long long>(r.shard_leaves), hex(r.shard_digest).c_str());
    if (r.planned)
        std::printf("  planned %llu units in %.2f s (a probe refinement %u levels deep estimates each block's cost)\n",
                    static_cast<unsigned long long>(r.units_total), r.plan_seconds, kProbeLevels);
    if (r.units_kept) std::printf("  %llu parts already there checked in %.2f s and kept\n",
                                  static_cast<unsigned long long>(r.units_kept), r.check_seconds);
    for (const std::string& why : r.replaced)
        std::printf("  refined again: %s\n", why.c_str());
    if (r.temporaries_removed)
        std::printf("  removed %llu temporaries of killed runs\n", static_cast<unsigned long long>(r.temporaries_removed));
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
    JobFiles files{{ref.input}, {}};
    for (const std::string& g : ref.grid_files)
        files.inputs.push_back(GridSet::file_of(g));
    check_files(files, context.report_path);
    scale_defaults_to_input(ref, cmd->count("--min-length") > 0, cmd->count("--sphere-center") > 0,
                            cmd->count("--sphere-radius") > 0);
    ref.piece_bytes = o.piece_mib << 20;
    ref.progress = progress_unless(context.quiet);
    ref.generator = context.generator;
    const PreparedRefineJob job = prepare_refine_job(ref);
    const DatasetJobResult r = run_dataset_job(job, d);
    print_dataset_summary(d, r);
    write_report(context.report_path, dataset_report_json(ref, job.description(), d.shard.index, d.shard.count, r),
                 "refine");
    return 0;
}

void add_options(CLI::App* cmd, RefineCommand& o) {
    RefineJobOptions& ref = o.job;
    cmd->add_option("input", ref.input, "Input .tets file, or a dataset directory")->required()->check(CLI::ExistingPath);
    cmd->add_option("-o,--output", ref.output,
                    "Output .tets file (appears when complete), or a dataset directory DIR (a name without an "
                    "extension: resumable, shards)")
        ->required();
    cmd->add_option("--min-length", ref.limits.min_length, "Never split edges no longer than this")
        ->capture_default_str()
        ->check(finite_number(0.0, true));
    cmd->add_option("--max-length", ref.limits.max_length, "Always split edges longer than this")
        ->check(finite_number(0.0, false));
    cmd->add_option("--max-level", ref.limits.max_level, "Create no vertex beyond this level")
        ->capture_default_str()
        ->check(CLI::Range(0u, kLevelCeiling));
    cmd->add_option("--shape-slack", ref.limits.shape_slack,
                    "Shape rule: the criterion may not split an edge longer than about 2^S times the size its "
                    "endpoints have earned (docs/algorithm.md)")
        ->capture_default_str()
        ->check(CLI::Range(0u, kMaxShapeSlack));
    cmd->add_option("--sphere-center", ref.sphere.center, "Built-in criterion: sphere centre x y z")
        ->capture_default_str();
    cmd->add_option("--sphere-radius", ref.sphere.radius, "Built-in criterion: sphere radius")
        ->capture_default_str()
        ->check(finite_number(0.0, false));
    cmd->add_option("--grid", ref.grid_files, "Load grids: FILE.vdb (all its scalar and vec3 grids) or FILE.vdb:NAME")
        ->check(CLI::ExistingFile | CLI::Validator(
                                        [](std::string& s) {
                                            return s.find(".vdb:") != std::string::npos ? std::string()
                                                                                        : std::string("not a file");
                                        },
                                        "FILE.vdb[:NAME]"));
    cmd->add_option("--split", ref.split_rules,
                    "Criterion NAME[:VALUE][@GRID], repeatable, OR-combined: crossing[:iso], surface[:iso], "
                    "error:TOL or error:P%, size, deform:TOL (docs/criteria.md)");
    cmd->add_option("--threads", ref.threads, "Worker threads (0: all cores; at most the cores there are)")
        ->capture_default_str()
        ->check(CLI::Range(0u, 65536u));
    cmd->add_option("--chunks", o.chunk_range, "Refine only input chunks A:B (half-open), e.g. for a cluster job");
    cmd->add_option("--shard", o.shard,
                    "With -o DIR: refine shard I of N (I from 0) of the dataset's work units, or 'auto' in a Slurm "
                    "array job (docs/cluster.md)");
    cmd->add_flag("--restart", o.restart, "With -o DIR: discard the dataset's earlier work instead of resuming it");
    cmd->add_option("--units", o.units, "With -o DIR: work units of a new dataset's plan")
        ->capture_default_str()
        ->check(CLI::Range(std::uint64_t(1), kMaxDatasetUnits));
    cmd->add_option("--piece-mib", o.piece_mib, "Flush an output piece at this size")
        ->capture_default_str()
        ->check(CLI::Range(1ull, 4096ull));
    cmd->add_option("--tokens-per-thread", ref.tokens_per_thread, "Chunks in flight per thread")
        ->capture_default_str()
        ->check(CLI::Range(1u, 64u));
    cmd->add_option("--edge-cache-bits", ref.limits.edge_cache_bits,
                    "log2 entries of each thread's edge decision cache (0: off)")
        ->capture_default_str()
        ->check(CLI::Range(0u, 24u));
}

int run(CLI::App* cmd, RefineCommand& o, const Context& context) {
    RefineJobOptions& ref = o.job;
    if (names_dataset(ref.output)) return run_dataset(cmd, o, context);
    if (!o.shard.empty() || o.restart || cmd->count("--units"))
        throw CLI::ValidationError("--shard", "--shard, --restart and --units write a dataset: give -o a directory "
                                              "(a name without an extension), not a file");
    if (!o.chunk_range.empty()) {
        const auto [first, end] = parse_chunks_option(o.chunk_range);
        ref.first_chunk = first;
        ref.end_chunk = end;
    }
    require_extension(ref.output, ".tets", "refine writes .tets files (tetstream export converts them)");
    JobFiles files{{ref.input}, {ref.output}};
    for (const std::string& g : ref.grid_files)
        files.inputs.push_back(GridSet::file_of(g));
    check_files(files, context.report_path);
    scale_defaults_to_input(ref, cmd->count("--min-length") > 0, cmd->count("--sphere-center") > 0,
                            cmd->count("--sphere-radius") > 0);
    ref.piece_bytes = o.piece_mib << 20;
    ref.progress = progress_unless(context.quiet);
    ref.generator = context.generator;
    const PreparedRefineJob job = prepare_refine_job(ref);
    const RefineJobResult r = run_refine_job(job, ref.output, {ref.first_chunk, ref.end_chunk});
    print_summary(ref, r);
    write_report(context.report_path, refine_report_json(ref, job.description(), r), "refine");
    return 0;
}

}  // namespace

Subcommand add_refine(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand("refine", "Refine every tetrahedron of a .tets file, streaming the leaves to disk");
    auto o = std::make_shared<RefineCommand>();
    o->job.limits.min_length = 0.005;
    add_options(cmd, *o);
    context.add_common(cmd);
    return {cmd, [cmd, o, &context] { return run(cmd, *o, context); }};
}

}  // namespace tetstream::cli
