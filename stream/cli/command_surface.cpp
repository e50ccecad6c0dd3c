// tetstream surface: the iso-surface of a vertex attribute over the leaves
// of a .tets file, by marching tetrahedra, out of core (iso_surface.h).
#include <chrono>
#include <cstdio>
#include <memory>

#include "cli.h"
#include "cli_progress.h"
#include "report_json.h"
#include "tetstream/core/printable.h"
#include "tetstream/stream/iso_surface.h"
#include "tetstream/stream/surface_writer.h"

namespace tetstream::cli {
namespace {

json iso_surface_json(const IsoSurfaceOptions& o, const IsoSurfaceReport& r, double seconds) {
    json j = {{"input", o.input},
              {"output", o.output},
              {"attribute", r.attribute_name},
              {"iso", o.iso},
              {"smooth_iterations", o.smooth_iterations},
              {"threads", r.threads},
              {"seconds", seconds},
              {"leaves", r.leaves},
              {"cut_leaves", r.cut_leaves},
              {"points", r.points},
              {"triangles", r.triangles},
              {"shared_points", r.shared_points},
              {"peak_seam_map", r.peak_seam_map},
              {"value_min", r.value_min},
              {"value_max", r.value_max}};
    if (r.edges_counted) {
        j["open_edges"] = r.open_edges;
        j["non_manifold_edges"] = r.non_manifold_edges;
    }
    return j;
}

void print_iso_surface(const IsoSurfaceOptions& o, const IsoSurfaceReport& r, double seconds) {
    std::printf(
        "%s: %llu triangles over %llu points, the level %g of '%s' cut from %llu of %llu leaves in %.3f s on "
        "%u threads\n",
        o.output.c_str(), static_cast<unsigned long long>(r.triangles), static_cast<unsigned long long>(r.points),
        o.iso, printable(r.attribute_name).c_str(), static_cast<unsigned long long>(r.cut_leaves),
        static_cast<unsigned long long>(r.leaves), seconds, r.threads);
    std::printf("  %llu points shared between chunks; values from %g to %g\n",
                static_cast<unsigned long long>(r.shared_points), r.value_min, r.value_max);
    if (r.edges_counted)
        std::printf("  smoothed %u times; %llu edges on the rim, %llu in three triangles or more\n",
                    o.smooth_iterations, static_cast<unsigned long long>(r.open_edges),
                    static_cast<unsigned long long>(r.non_manifold_edges));
    if (r.triangles == 0)
        std::fprintf(stderr,
                     "tetstream surface: warning: the level %g is outside the values (%g to %g): the surface is "
                     "empty\n",
                     o.iso, r.value_min, r.value_max);
}

}  // namespace

Subcommand add_surface(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand(
        "surface", "Extract the iso-surface of a vertex attribute from the leaves (marching tetrahedra, out of core)");
    auto o = std::make_shared<IsoSurfaceOptions>();
    cmd->add_option("file", o->input, "Leaves (.tets), or a dataset directory")->required()->check(CLI::ExistingPath);
    cmd->add_option("-o,--output", o->output, std::string("Output surface: ") + surface_formats())->required();
    cmd->add_option("--attribute", o->attribute, "Vertex attribute whose level set is taken (default: the first)");
    cmd->add_option("--iso", o->iso, "The level: a corner below it is inside")
        ->capture_default_str()
        ->check(any_finite_number());
    cmd->add_option("--smooth", o->smooth_iterations,
                    "Taubin smoothing iterations over the triangles (holds the surface in memory)")
        ->capture_default_str()
        ->check(CLI::Range(0u, 10000u));
    add_threads_option(cmd, o->threads);
    context.add_common(cmd);
    return {cmd, [o, &context] {
                if (!is_surface_format(o->output))
                    throw CLI::ValidationError("-o", printable(o->output) + ": surface writes " + surface_formats());
                check_files({{o->input}, {o->output}}, context.report_path);
                o->progress = progress_unless(context.quiet);
                o->generator = context.generator;
                const auto start = std::chrono::steady_clock::now();
                const IsoSurfaceReport r = extract_iso_surface(*o);
                const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                print_iso_surface(*o, r, seconds);
                write_report(context.report_path, iso_surface_json(*o, r, seconds), "surface");
                return 0;
            }};
}

}  // namespace tetstream::cli
