// tetstream demo: gen box -> refine -> verify -> export; see demo.h.
#include "demo.h"

#include "report_json.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "tetstream/criteria/grid_set.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/refine_job.h"

namespace tetstream::cli {

int run_demo(const DemoOptions& o) {
    std::filesystem::create_directories(o.directory);
    const std::string box_path = o.directory + "/box.tets";
    const std::string leaves_path = o.directory + "/leaves.tets";
    const std::string vtu_path = o.directory + "/leaves.vtu";

    GenBoxOptions box;
    box.cells = {o.cells, o.cells, o.cells};
    box.jitter = o.jitter;
    box.seed = o.seed;
    box.output = box_path;
    box.generator = "tetstream demo";
    const TetsSummary b = gen_box(box);
    json report;
    report["gen"] = gen_report_json(box, b);
    std::printf("tetstream demo\n");
    std::printf("  1. gen box     %s: %ux%ux%u cells, %llu tetrahedra in %llu chunks (jitter %g, seed %llu)\n",
                box_path.c_str(), o.cells, o.cells, o.cells, static_cast<unsigned long long>(b.tet_count),
                static_cast<unsigned long long>(b.chunk_count), o.jitter, static_cast<unsigned long long>(o.seed));

    // A narrow-band level set of the sphere, built in memory with OpenVDB's
    // tools (voxel h/2), sampled by the `surface` criterion.
    auto grids = std::make_shared<GridSet>();
    grids->add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, o.min_length / 2, 3.0, "phi"));
    std::printf("  2. grid        sphere level set r = 0.3 built in memory: voxel %g, %llu active voxels\n",
                o.min_length / 2, static_cast<unsigned long long>(grids->fields()[0].scalar->activeVoxelCount()));

    RefineJobOptions ref;
    ref.input = box_path;
    ref.output = leaves_path;
    ref.threads = o.threads;
    ref.limits.min_length = o.min_length;
    ref.limits.max_level = o.max_level;
    ref.grids = grids;
    ref.split_rules = {"surface@phi"};
    ref.generator = "tetstream demo";
    const PreparedRefineJob job = prepare_refine_job(ref);
    const RefineJobResult r = run_refine_job(job, ref.output, {ref.first_chunk, ref.end_chunk});
    report["refine"] = refine_report_json(ref, job.description(), r);
    std::printf(
        "  3. refine      %s: --split surface (sign change or |phi(m)| < |b-a|/2), --min-length %g, "
        "max level %u; grid laid out in %.2f s\n",
        leaves_path.c_str(), o.min_length, o.max_level, r.prepare_seconds);
    std::printf(
        "                 %llu leaves in %.3f s (%.2f million leaves/s, %u threads), %.1f MB; per leaf %.3f "
        "criterion calls, %.3f grid samples; digest %016llx\n",
        static_cast<unsigned long long>(r.counters.leaves), r.seconds, double(r.counters.leaves) / r.seconds * 1e-6,
        r.threads, double(r.output_bytes) * 1e-6, double(r.counters.evaluations) / double(r.counters.leaves),
        double(r.grid_samples) / double(r.counters.leaves), static_cast<unsigned long long>(r.output.digest));

    VerifyOptions ver;
    ver.input = leaves_path;
    ver.reference = box_path;
    ver.threads = o.threads;
    const VerifyReport v = verify_mesh(ver);
    report["verify"] = verify_report_json(ver, v);
    std::printf(
        "  4. verify      %llu interior faces shared by two leaves, %llu boundary faces on the box, %llu "
        "inverted; volume %.15f (box %.15f, relative error %.1e)\n",
        static_cast<unsigned long long>(v.interior_faces), static_cast<unsigned long long>(v.boundary_faces),
        static_cast<unsigned long long>(v.inverted), v.volume, v.reference_volume,
        std::fabs(v.volume - v.reference_volume) / v.reference_volume);
    for (const auto& e : v.errors)
        std::printf("                 %s\n", e.c_str());

    ExportOptions exp;
    exp.input = leaves_path;
    exp.output = vtu_path;
    exp.threads = o.threads;
    const ExportReport x = export_mesh(exp);
    report["export"] = export_report_json(exp, x);
    write_report(o.report, report, "demo");
    std::printf("  5. export      %s: %llu points, %llu tetrahedra, point data level and phi (open it in ParaView)\n",
                vtu_path.c_str(), static_cast<unsigned long long>(x.points),
                static_cast<unsigned long long>(x.tetrahedra));
    std::printf("%s\n", v.ok ? "demo: OK" : "demo: FAILED (verification)");
    return v.ok ? 0 : 1;
}

}  // namespace tetstream::cli
