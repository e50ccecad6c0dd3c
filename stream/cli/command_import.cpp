// tetstream import: a Gmsh, MEDIT, VTK or TetGen mesh to .tets.
#include <cstdio>
#include <memory>

#include "cli.h"
#include "cli_progress.h"
#include "report_json.h"

namespace tetstream::cli {

Subcommand add_import(CLI::App& app, Context& context) {
    CLI::App* cmd = app.add_subcommand(
        "import",
        "Convert a Gmsh .msh (4.1, 2.2), MEDIT .mesh, VTK .vtu or legacy .vtk, or TetGen .ele/.node mesh to .tets");
    auto imp = std::make_shared<ImportOptions>();
    cmd->add_option("input", imp->input, "Input mesh")->required()->check(CLI::ExistingFile);
    cmd->add_option("-o,--output", imp->output, "Output .tets file")->required();
    cmd->add_option("--chunk-tets", imp->chunk_tets, "Tetrahedra per chunk (Hilbert order)")
        ->capture_default_str()
        ->check(CLI::Range(1ull, 1ull << 28));
    auto memory_mib = std::make_shared<std::uint64_t>(0);
    cmd->add_option("--memory-mib", *memory_mib,
                    "Import in bounded memory: about this many MiB, plus two bits a node, whatever the mesh's size "
                    "(binary Gmsh MSH 4.1, or .vtu with binary arrays; scratch files beside the output)")
        ->check(CLI::Range(1ull, 1ull << 30));
    context.add_common(cmd);
    return {cmd, [imp, memory_mib, &context] {
                imp->memory_bytes = *memory_mib << 20;
                require_extension(imp->output, ".tets", "import writes .tets files");
                check_files({import_input_files(imp->input), {imp->output}}, context.report_path);
                imp->generator = context.generator;
                imp->progress = progress_unless(context.quiet);
                const ImportReport r = import_mesh(*imp);
                std::printf("%s: %llu tetrahedra, %llu vertices (%llu nodes read, %llu reoriented) in %llu chunks\n",
                            imp->output.c_str(), static_cast<unsigned long long>(r.tetrahedra),
                            static_cast<unsigned long long>(r.vertices), static_cast<unsigned long long>(r.nodes),
                            static_cast<unsigned long long>(r.reoriented),
                            static_cast<unsigned long long>(r.summary.chunk_count));
                if (r.regions || r.boundaries)
                    std::printf("  tags: %llu regions, %llu boundaries; %llu tagged triangles on tetrahedra's faces\n",
                                static_cast<unsigned long long>(r.regions),
                                static_cast<unsigned long long>(r.boundaries),
                                static_cast<unsigned long long>(r.boundary_triangles));
                if (!r.fields.empty() || r.levels) {
                    std::string fields;
                    for (const std::string& f : r.fields)
                        fields += (fields.empty() ? "" : ", ") + f;
                    std::printf("  point data: %s%s%s\n", fields.empty() ? "" : fields.c_str(),
                                fields.empty() || !r.levels ? "" : "; ", r.levels ? "the vertices' levels" : "");
                }
                if (!r.cell_values.empty()) {
                    std::string values;
                    for (const std::string& c : r.cell_values)
                        values += (values.empty() ? "" : ", ") + c;
                    std::printf("  cell data: %s\n", values.c_str());
                }
                for (const std::string& f : r.dropped_fields)
                    std::fprintf(stderr,
                                 "tetstream import: %s: point data '%s' is not carried (a vertex holds 4 values "
                                 "of 1- or 3-component arrays, names of at most 31 bytes, each once)\n",
                                 imp->input.c_str(), f.c_str());
                for (const std::string& c : r.dropped_cell_data)
                    std::fprintf(stderr,
                                 "tetstream import: %s: cell data '%s' is not carried (a cell holds 8 values of "
                                 "numeric 1- or 3-component arrays, names of at most 31 bytes, each once; the "
                                 "leaves' 'element' array maps them to the input's cells)\n",
                                 imp->input.c_str(), c.c_str());
                if (r.unmatched_triangles)
                    std::fprintf(stderr,
                                 "tetstream import: %s: %llu tagged triangles lie on no tetrahedron's face: "
                                 "their tags are dropped\n",
                                 imp->input.c_str(), static_cast<unsigned long long>(r.unmatched_triangles));
                if (r.duplicate_triangles)
                    std::fprintf(stderr,
                                 "tetstream import: %s: %llu tagged triangles repeat an earlier one: the "
                                 "first one's tag is kept\n",
                                 imp->input.c_str(), static_cast<unsigned long long>(r.duplicate_triangles));
                if (r.high_order_cells) {
                    std::fprintf(stderr,
                                 "tetstream import: %s: %llu higher-order cells taken by their corners (their other "
                                 "nodes dropped: the refined mesh is linear):\n",
                                 imp->input.c_str(), static_cast<unsigned long long>(r.high_order_cells));
                    for (const auto& k : r.high_order_kinds)
                        std::fprintf(stderr, "  %s\n", k.c_str());
                }
                if (r.other_cells) {
                    std::fprintf(stderr, "tetstream import: %s: skipped %llu cells that are not tetrahedra:\n",
                                 imp->input.c_str(), static_cast<unsigned long long>(r.other_cells));
                    for (const auto& k : r.other_cell_kinds)
                        std::fprintf(stderr, "  %s\n", k.c_str());
                }
                write_report(context.report_path, import_report_json(*imp, r), "import");
                return 0;
            }};
}

}  // namespace tetstream::cli
