// tetstream CLI — the refine job's options; see refine_options.h.
#include "refine_options.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "cli_progress.h"
#include "tetstream/criteria/grid_set.h"

namespace tetstream::cli {
namespace {

/// The defaults the options do not set, relative to the input's bounding
/// box: --min-length 0.005 and the built-in sphere (centre 0.5, radius 0.3)
/// are the unit box's, and a mesh in other units (millimetres, a part of
/// size 200) gets them in proportion: the same refinement, not none or one
/// that fills the disk.
void scale_defaults(RefineJobOptions& ref, const Vec3& lo, const Vec3& hi, bool min_length_given, bool center_given,
                    bool radius_given) {
    if (min_length_given && center_given && radius_given) return;
    const double size = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
    if (!(size > 0) || !std::isfinite(size)) return;
    if (!min_length_given) ref.limits.min_length = 0.005 * size;
    const bool sphere = ref.split_rules.empty();
    if (sphere && !center_given)
        for (int a = 0; a < 3; ++a)
            ref.sphere.center[a] = 0.5 * (lo[a] + hi[a]);
    if (sphere && !radius_given) ref.sphere.radius = 0.3 * size;
    const bool unit_box = size == 1.0 && lo == Vec3{0, 0, 0};
    if (unit_box) return;
    std::printf("  defaults for a mesh of size %g: --min-length %g", size, ref.limits.min_length);
    if (sphere)
        std::printf(", built-in sphere centre (%g, %g, %g) radius %g", ref.sphere.center[0], ref.sphere.center[1],
                    ref.sphere.center[2], ref.sphere.radius);
    std::printf("\n");
}

}  // namespace

void scale_criterion_defaults(CLI::App* cmd, RefineJobOptions& ref, const Vec3& lo, const Vec3& hi) {
    scale_defaults(ref, lo, hi, cmd->count("--min-length") > 0, cmd->count("--sphere-center") > 0,
                   cmd->count("--sphere-radius") > 0);
}

ShardSpec shard_option(const std::string& text) {
    try {
        if (text.empty()) return {};
        if (text == "auto") return shard_from_slurm_environment();
        return parse_shard(text);
    } catch (const SettingError& e) {
        throw CLI::ValidationError("--shard", e.what());
    }
}

void finish_refine_options(CLI::App* cmd, RefineCommand& o, const Context& context) {
    RefineJobOptions& ref = o.job;
    if (cmd->count("--breadth-first-elements") && ref.traversal != Traversal::breadth_first)
        throw CLI::ValidationError("--breadth-first-elements", "applies to --traversal breadth-first only");
    JobFiles files{{ref.input}, {}};
    if (!names_dataset(ref.output)) files.outputs.push_back(ref.output);
    for (const std::string& g : ref.grid_files)
        files.inputs.push_back(GridSet::file_of(g));
    check_files(files, context.report_path);
    const TetsSummary h = TetsReader(ref.input).summary();
    scale_criterion_defaults(cmd, ref, h.bbox_min, h.bbox_max);
    ref.piece_bytes = o.piece_mib << 20;
    ref.progress = progress_unless(context.quiet);
    ref.generator = context.generator;
}

void add_criterion_options(CLI::App* cmd, RefineJobOptions& ref) {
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
    cmd->add_option(
        "--split", ref.split_rules,
        "Criterion NAME[:VALUE][@GRID], repeatable, OR-combined: crossing[:iso], surface[:iso], "
        "error:TOL or error:P%, size, deform:TOL; inner[@GRID]: also Fig. 4's face and inner points where the "
        "level of a crossing or surface rule lies inside a face or tetrahedron; marks[@GRID]: mark "
        "such leaves' edges for splitting instead (docs/criteria.md)");
    add_threads_option(cmd, ref.threads);
    cmd->add_option("--edge-cache-bits", ref.limits.edge_cache_bits,
                    "log2 entries of each thread's edge decision cache (0: off)")
        ->capture_default_str()
        ->check(CLI::Range(0u, 24u));
}

void add_refine_options(CLI::App* cmd, RefineCommand& o) {
    RefineJobOptions& ref = o.job;
    cmd->add_option("input", ref.input, "Input .tets file, or a dataset directory")
        ->required()
        ->check(CLI::ExistingPath);
    cmd->add_option("-o,--output", ref.output,
                    "Output .tets file (appears when complete), or a dataset directory DIR (a name without an "
                    "extension: resumable, shards)")
        ->required();
    add_criterion_options(cmd, ref);
    cmd->add_option("--chunks", o.chunk_range, "Refine only input chunks A:B (half-open), e.g. for a cluster job");
    cmd->add_option("--shard", o.shard,
                    "With -o DIR: refine shard I of N (I from 0) of the dataset's work units, or 'auto' in a Slurm "
                    "array job (docs/cluster.md)");
    cmd->add_flag("--restart", o.restart, "With -o DIR: discard the dataset's earlier work instead of resuming it");
    cmd->add_flag("--plan-only", o.plan_only,
                  "With -o DIR: make the dataset's plan (estimate the work, cut it into units) and stop, once before "
                  "an array of shards");
    cmd->add_option("--units", o.units, "With -o DIR: work units of a new dataset's plan")
        ->capture_default_str()
        ->check(CLI::Range(std::uint64_t(1), kMaxDatasetUnits));
    cmd->add_option("--piece-mib", o.piece_mib, "Flush an output piece at this size")
        ->capture_default_str()
        ->check(CLI::Range(1ull, 4096ull));
    cmd->add_option("--tokens-per-thread", ref.tokens_per_thread, "Chunks in flight per thread")
        ->capture_default_str()
        ->check(CLI::Range(1u, 64u));
    const std::map<std::string, Traversal> traversals{{"depth-first", Traversal::depth_first},
                                                      {"breadth-first", Traversal::breadth_first}};
    cmd->add_option("--traversal", ref.traversal,
                    "depth-first (one input tetrahedron at a time) or breadth-first (a work block level by level, "
                    "each distinct edge decided once): the same leaves and digest (docs/algorithm.md)")
        ->transform(CLI::CheckedTransformer(traversals))
        ->default_str("depth-first");
    cmd->add_option("--breadth-first-elements", ref.breadth_first.max_elements,
                    "Breadth-first: elements a work block's tree may hold on each thread (52 bytes each, plus "
                    "vertices and edges); past it, the rest of the block is refined depth-first")
        ->capture_default_str()
        ->check(CLI::Range(kMinBreadthFirstElements, kMaxBreadthFirstElements));
}

}  // namespace tetstream::cli
