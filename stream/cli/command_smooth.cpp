// tetstream smooth: smart Laplacian smoothing of the leaves, the input's
// vertices, edges and faces kept, out of core (smooth_mesh.h).
#include <chrono>
#include <cstdio>
#include <memory>

#include "cli.h"
#include "cli_progress.h"
#include "report_json.h"
#include "tetstream/stream/smooth_mesh.h"

namespace tetstream::cli {
namespace {

json quality_json(const QualitySummary& q) {
    return {{"worst", q.worst}, {"p1", q.p1}, {"median", q.median}};
}

json smooth_json(const SmoothOptions& o, const SmoothReport& r, double seconds) {
    return {{"input", o.input},
            {"output", o.output},
            {"iterations", o.iterations},
            {"threads", r.threads},
            {"seconds", seconds},
            {"leaves", r.leaves},
            {"free_vertices", r.free_vertices},
            {"face_vertices", r.face_vertices},
            {"fixed_vertices", r.fixed_vertices},
            {"moved", r.moved},
            {"sent_back", r.sent_back},
            {"passes", r.passes},
            {"radius_ratio_before", quality_json(r.before)},
            {"radius_ratio_after", quality_json(r.after)}};
}

void print_smooth(const SmoothOptions& o, const SmoothReport& r, double seconds) {
    std::printf("%s: %llu leaves smoothed %u times in %.3f s on %u threads (%llu passes)\n", o.output.c_str(),
                static_cast<unsigned long long>(r.leaves), o.iterations, seconds, r.threads,
                static_cast<unsigned long long>(r.passes));
    std::printf("  vertices: %llu free, %llu on an input face (kept in its plane), %llu kept\n",
                static_cast<unsigned long long>(r.free_vertices), static_cast<unsigned long long>(r.face_vertices),
                static_cast<unsigned long long>(r.fixed_vertices));
    if (!r.moved.empty())
        std::printf("  last iteration: %llu moved, %llu moves sent back by the leaves' check\n",
                    static_cast<unsigned long long>(r.moved.back()),
                    static_cast<unsigned long long>(r.sent_back.back()));
    std::printf("  radius ratio  worst %.4f -> %.4f, 1st percentile %.4f -> %.4f, median %.4f -> %.4f\n",
                r.before.worst, r.after.worst, r.before.p1, r.after.p1, r.before.median, r.after.median);
    if (r.free_vertices + r.face_vertices == 0)
        std::fprintf(stderr, "tetstream smooth: warning: no vertex may move (all are the input's or on its edges)\n");
}

}  // namespace

Subcommand add_smooth(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand(
        "smooth", "Smooth the leaves (smart Laplacian), the input's vertices, edges and faces kept, out of core");
    auto o = std::make_shared<SmoothOptions>();
    cmd->add_option("file", o->input, "Leaves (.tets), or a dataset directory")->required()->check(CLI::ExistingPath);
    cmd->add_option("-o,--output", o->output, "Output leaves (.tets)")->required();
    cmd->add_option("--iterations", o->iterations, "Smoothing iterations")
        ->capture_default_str()
        ->check(CLI::Range(1u, 1000u));
    add_threads_option(cmd, o->threads);
    context.add_common(cmd);
    return {cmd, [o, &context] {
                require_extension(o->output, ".tets", "smooth writes leaves");
                check_files({{o->input}, {o->output}}, context.report_path);
                o->progress = progress_unless(context.quiet);
                o->generator = context.generator;
                const auto start = std::chrono::steady_clock::now();
                const SmoothReport r = smooth_mesh(*o);
                const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                print_smooth(*o, r, seconds);
                write_report(context.report_path, smooth_json(*o, r, seconds), "smooth");
                return 0;
            }};
}

}  // namespace tetstream::cli
