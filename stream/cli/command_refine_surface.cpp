// tetstream refine-surface: a triangle surface refined by the triangle rule
// (surface_refine.h), with refine's criteria and limits.
#include <algorithm>
#include <cstdio>
#include <limits>
#include <memory>

#include "cli.h"
#include "refine_options.h"
#include "report_json.h"
#include "tetstream/core/printable.h"
#include "tetstream/criteria/grid_set.h"
#include "tetstream/stream/surface_refine.h"

namespace tetstream::cli {
namespace {

struct RefineSurfaceCommand {
    RefineSurfaceCommand() { job.limits.min_length = 0.005; }  // the unit box's; scaled to the surface's size
    RefineJobOptions job;
};

/// The output's extension is one write_surface takes, as a usage error.
void require_surface_extension(const std::string& path) {
    if (!is_surface_format(path))
        throw CLI::ValidationError("-o", printable(path) + ": refine-surface writes " + surface_formats());
}

void surface_bounds(const SurfaceMesh& s, Vec3& lo, Vec3& hi) {
    const double inf = std::numeric_limits<double>::infinity();
    lo = {inf, inf, inf};
    hi = {-inf, -inf, -inf};
    for (const auto& p : s.points)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min<double>(lo[a], p[a]);
            hi[a] = std::max<double>(hi[a], p[a]);
        }
}

json surface_report_json(const RefineJobOptions& o, const SurfaceRefineResult& r) {
    const RefineCounters& c = r.counters;
    return {
        {"input", o.input},
        {"output", o.output},
        {"threads", r.threads},
        {"seconds", r.seconds},
        {"input_points", r.input_points},
        {"input_triangles", r.input_triangles},
        {"points", r.surface.points.size()},
        {"triangles", r.surface.triangles.size()},
        {"splits", c.splits},
        {"edge_decisions", c.decisions},
        {"criterion_calls", c.evaluations},
        {"edge_cache_hits", c.cache_hits},
        {"deepest_chain", c.max_depth},
        {"limits", limits_json(o.limits)},
        {"criterion", o.split_rules.empty()
                          ? json{{"name", "analytic sphere"}, {"center", o.sphere.center}, {"radius", o.sphere.radius}}
                          : json{{"name", "grid"}, {"split", o.split_rules}, {"grids", o.grid_files}}}};
}

int run(CLI::App* cmd, RefineSurfaceCommand& c, const Context& context) {
    RefineJobOptions& ref = c.job;
    require_surface_extension(ref.output);
    JobFiles files{{ref.input}, {ref.output}};
    for (const std::string& g : ref.grid_files)
        files.inputs.push_back(GridSet::file_of(g));
    check_files(files, context.report_path);
    const SurfaceMesh surface = read_surface(ref.input);
    Vec3 lo, hi;
    surface_bounds(surface, lo, hi);
    scale_criterion_defaults(cmd, ref, lo, hi);
    ref.generator = context.generator;
    const PreparedRefineJob job = prepare_refine_job(ref);
    const SurfaceRefineResult r = refine_surface_job(job, surface, ref.input);
    write_surface(ref.output, r.surface, job.description().attribute_names, ref.generator);
    const double triangles = double(std::max<std::size_t>(1, r.surface.triangles.size()));
    std::printf("%s: %zu triangles over %zu points from %llu triangles in %.3f s on %u threads\n", ref.output.c_str(),
                r.surface.triangles.size(), r.surface.points.size(), static_cast<unsigned long long>(r.input_triangles),
                r.seconds, r.threads);
    std::printf("  %.3f criterion calls and %.3f edge decisions a triangle; deepest chain %u splits\n",
                double(r.counters.evaluations) / triangles, double(r.counters.decisions) / triangles,
                r.counters.max_depth);
    if (r.counters.splits == 0)
        std::fprintf(stderr,
                     "tetstream refine-surface: warning: no edge was split, the output is the input surface: check "
                     "the criterion and the limits against the surface\n");
    write_report(context.report_path, surface_report_json(ref, r), "refine-surface");
    return 0;
}

}  // namespace

Subcommand add_refine_surface(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand(
        "refine-surface", "Refine a triangle surface (.stl, .obj, .ply) by the triangle rule, with refine's criteria");
    auto c = std::make_shared<RefineSurfaceCommand>();
    cmd->add_option("input", c->job.input, "Input surface: .stl (ASCII or binary), .obj, .ply")
        ->required()
        ->check(CLI::ExistingFile);
    cmd->add_option("-o,--output", c->job.output, std::string("Output surface: ") + surface_formats())->required();
    add_criterion_options(cmd, c->job);
    context.add_common(cmd);
    return {cmd, [cmd, c, &context] { return run(cmd, *c, context); }};
}

}  // namespace tetstream::cli
