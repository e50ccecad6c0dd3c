// tetstream CLI — job reports as JSON; see report_json.h.
#include "report_json.h"

#include <cmath>
#include <cstdio>

#include "cli.h"
#include "tetstream/stream/atomic_file.h"

namespace tetstream::cli {

json summary_json(const TetsSummary& s) {
    return {{"chunks", s.chunk_count}, {"tetrahedra", s.tet_count}, {"vertex_records", s.vertex_records},
            {"volume", s.volume},      {"bbox_min", s.bbox_min},    {"bbox_max", s.bbox_max},
            {"digest", hex_digest(s.digest)}};
}

json gen_report_json(const GenBoxOptions& o, const TetsSummary& s) {
    return {{"output", o.output}, {"file", summary_json(s)}};
}

json import_report_json(const ImportOptions& o, const ImportReport& r) {
    return {{"input", o.input},
            {"output", o.output},
            {"nodes", r.nodes},
            {"vertices", r.vertices},
            {"tetrahedra", r.tetrahedra},
            {"reoriented", r.reoriented},
            {"skipped_cells", r.other_cells},
            {"skipped_cell_kinds", r.other_cell_kinds},
            {"high_order_cells", r.high_order_cells},
            {"high_order_cell_kinds", r.high_order_kinds},
            {"regions", r.regions},
            {"boundaries", r.boundaries},
            {"boundary_triangles", r.boundary_triangles},
            {"unmatched_triangles", r.unmatched_triangles},
            {"duplicate_triangles", r.duplicate_triangles},
            {"fields", r.fields},
            {"dropped_fields", r.dropped_fields},
            {"cell_values", r.cell_values},
            {"dropped_cell_data", r.dropped_cell_data},
            {"levels", r.levels},
            {"file", summary_json(r.summary)}};
}

json limits_json(const RefineLimits& l) {
    return {{"min_length", l.min_length},
            {"max_level", l.max_level},
            {"max_length", std::isinf(l.max_length) ? json(nullptr) : json(l.max_length)}};
}

json refine_report_json(const RefineJobOptions& o, const PreparedRefineJob::Description& job,
                        const RefineJobResult& r) {
    const RefineCounters& c = r.counters;
    // The criterion as given: the grid rules, or the built-in sphere.
    const json criterion = job.grid_rules ? json{{"name", "grid"},
                                                 {"split", job.split_rules},
                                                 {"grids", job.grid_files},
                                                 {"attributes", job.attribute_names},
                                                 {"grid_samples", r.grid_samples},
                                                 {"face_splits", r.inner_points.face_points},
                                                 {"inner_points", r.inner_points.inner_points},
                                                 {"mark_rounds", job.mark_rounds},
                                                 {"marked_edges", job.marked_edges},
                                                 {"mark_seconds", job.mark_seconds},
                                                 {"mark_samples", job.mark_samples},
                                                 {"prepare_seconds", r.prepare_seconds},
                                                 {"grid_read_seconds", job.grid_read_seconds},
                                                 {"grid_layout_seconds", job.grid_layout_seconds}}
                                          : json{{"name", "analytic sphere"},
                                                 {"center", job.sphere.center},
                                                 {"radius", job.sphere.radius},
                                                 {"prepare_seconds", r.prepare_seconds}};
    return {{"input", o.input},
            {"output", o.output},
            {"chunks", {o.first_chunk, o.first_chunk + r.input_chunks}},
            {"threads", r.threads},
            {"tokens", r.tokens},
            {"seconds", r.seconds},
            {"input_tetrahedra", r.input_tets},
            {"leaves", c.leaves},
            {"splits", c.splits},
            {"edge_decisions", c.decisions},
            {"criterion_calls", c.evaluations},
            {"edge_cache_hits", c.cache_hits},
            {"inputs_settled_whole", c.settled},
            {"midpoints", c.midpoints},
            {"deepest_chain", c.max_depth},
            {"max_stack", c.max_stack},
            {"max_pool", c.max_pool},
            {"traversal", traversal_name(o.traversal)},
            {"breadth_first_max_elements", c.max_elements},
            {"breadth_first_elements_refined_depth_first", c.depth_first_elements},
            {"pieces_flushed_early", r.flushed_pieces},
            {"output_bytes", r.output_bytes},
            {"limits", limits_json(job.limits)},
            {"criterion", criterion},
            {"file", summary_json(r.output)}};
}

json dataset_report_json(const RefineJobOptions& o, const PreparedRefineJob::Description& job, std::uint64_t shard,
                         std::uint64_t shards, const DatasetJobResult& r) {
    json report = refine_report_json(o, job, r.refined);
    report.erase("chunks");
    report["dataset"] = {{"directory", o.output},
                         {"shard", {shard, shards}},
                         {"units", {r.shard_units.first, r.shard_units.end}},
                         {"units_total", r.units_total},
                         {"units_refined", r.units_refined},
                         {"units_kept", r.units_kept},
                         {"units_replaced", r.replaced},
                         {"units_missing_in_dataset", r.units_missing},
                         {"shard_leaves", r.shard_leaves},
                         {"shard_digest", hex_digest(r.shard_digest)},
                         {"shard_estimated_cost", r.shard_cost},
                         {"plan_estimated_cost", r.plan_cost},
                         {"planned", r.planned},
                         {"plan_seconds", r.plan_seconds},
                         {"check_seconds", r.check_seconds}};
    return report;
}

json verify_report_json(const VerifyOptions& o, const VerifyReport& r) {
    return {{"file", o.input},
            {"input", o.reference},
            {"ok", r.ok},
            {"errors", r.errors},
            {"errors_total", r.errors_total},
            {"leaves", r.leaves},
            {"interior_faces", r.interior_faces},
            {"boundary_faces", r.boundary_faces},
            {"inverted", r.inverted},
            {"worst_radius_ratio", r.worst_radius_ratio},
            {"radius_ratio_p1", r.radius_ratio_p1},
            {"volume", r.volume},
            {"boundary_area", r.boundary_area},
            {"input_volume", r.reference_volume},
            {"input_chunks", {r.covered_first, r.covered_end}},
            {"input_tetrahedra_covered", r.covered_tets},
            {"input_boundary_area", r.reference_boundary_area},
            {"peak_open_faces", r.peak_open_faces},
            {"threads", r.threads}};
}

json export_report_json(const ExportOptions& o, const ExportReport& r) {
    return {{"file", o.input},
            {"output", o.output},
            {"points", r.points},
            {"tetrahedra", r.tetrahedra},
            {"pieces", r.pieces},
            {"shared_points", r.shared_points},
            {"peak_boundary_map", r.peak_boundary_map},
            {"threads", r.threads}};
}

void write_report(const std::string& path, json report, const std::string& command) {
    if (path.empty()) return;
    report["command"] = command;
    report["version"] = TETSTREAM_VERSION;
    const std::string text = report.dump(2) + "\n";
    AtomicOutputFile out(path);
    out.write(text.data(), text.size());
    out.commit();
}

}  // namespace tetstream::cli
