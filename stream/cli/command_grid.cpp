// tetstream grid: OpenVDB level sets made (sphere, box, platonic, from-mesh)
// and .vdb files described (info); the work is in grid_commands.cpp.
#include <algorithm>
#include <cmath>
#include <memory>

#include "cli.h"
#include "grid_commands.h"

namespace tetstream::cli {
namespace {

/// A grid name the rest of the tools can carry: in FILE.vdb:NAME and
/// --split ...@NAME specs (no ':' or '@'), as a .tets attribute name (31
/// bytes, and ".x" for a vec3's components), and as an XML array name;
/// "level" is export's own array.
CLI::Validator grid_name_validator() {
    return CLI::Validator(
        [](std::string& name) -> std::string {
            if (name.empty() || name.size() > 27) return "a grid name has 1 to 27 characters";
            for (const char c : name)
                if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-')
                    return "a grid name has letters, digits, '_' and '-' only";
            if (name == "level") return "'level' is the name of the leaves' level array: choose another";
            return {};
        },
        "NAME");
}

struct GridCommand {
    GridMakeOptions make;
    std::array<double, 3> center{0.5, 0.5, 0.5}, min{0.2, 0.2, 0.2}, max{0.8, 0.8, 0.8};
    double radius = 0.3, scale = 0.3;
    int faces = 12;
    std::string surface, info_path;
    bool allow_open = false;
    CLI::App *sphere = nullptr, *box = nullptr, *platonic = nullptr, *from_mesh = nullptr, *info = nullptr;
};

void add_make_options(CLI::App* c, GridMakeOptions& make) {
    c->add_option("--voxel", make.voxel, "Voxel size (default: 0.0025 for the default shape, in proportion for another size)")
        ->check(finite_number(0.0, false));
    c->add_option("--half-width", make.half_width, "Narrow band half-width in voxels")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 1000.0));
    c->add_option("--name", make.name, "Grid name: letters, digits, '_' and '-', at most 27 (not 'level')")
        ->capture_default_str()
        ->check(grid_name_validator());
    c->add_option("-o,--output", make.output, "Output .vdb file")->required();
}

void add_subcommands(CLI::App* grid, GridCommand& g) {
    g.sphere = grid->add_subcommand("sphere", "A sphere level set (tools::createLevelSetSphere)");
    g.sphere->add_option("--center", g.center, "Centre x y z")->capture_default_str();
    g.sphere->add_option("--radius", g.radius, "Radius")->capture_default_str()->check(finite_number(0.0, false));
    g.box = grid->add_subcommand("box", "An axis-aligned box level set (tools::createLevelSetBox)");
    g.box->add_option("--min", g.min, "Lower corner x y z")->capture_default_str();
    g.box->add_option("--max", g.max, "Upper corner x y z")->capture_default_str();
    g.platonic = grid->add_subcommand("platonic", "A platonic solid level set (tools::createLevelSetPlatonic)");
    g.platonic->add_option("--faces", g.faces, "4, 6, 8, 12 or 20")->capture_default_str();
    g.platonic->add_option("--scale", g.scale, "Size")->capture_default_str()->check(finite_number(0.0, false));
    g.platonic->add_option("--center", g.center, "Centre x y z")->capture_default_str();
    g.from_mesh = grid->add_subcommand("from-mesh", "A level set of a closed surface (tools::meshToLevelSet)");
    g.from_mesh->add_option("surface", g.surface, "Surface .stl, .obj or .ply")->required()->check(CLI::ExistingFile);
    g.from_mesh->add_flag("--allow-open", g.allow_open,
                          "Make a level set of a surface that is not closed (its inside is OpenVDB's guess)");
    for (CLI::App* c : {g.sphere, g.box, g.platonic, g.from_mesh})
        add_make_options(c, g.make);
    g.info = grid->add_subcommand("info", "Describe the grids of a .vdb file");
    g.info->add_option("file", g.info_path, "A .vdb file")->required()->check(CLI::ExistingFile);
}

/// The default voxel is relative to the shape (0.0025 for the default
/// shapes): a shape of another size gets the same resolution.
void default_voxel(GridCommand& g, CLI::App* c, double size, double voxels_across) {
    g.make.voxel_given = c->count("--voxel") > 0;
    if (!g.make.voxel_given && std::isfinite(size) && size > 0) g.make.voxel = size / voxels_across;
}

int run(GridCommand& g, const Context& context) {
    if (*g.info) {
        check_files({{g.info_path}, {}}, context.report_path);
        return run_grid_info(g.info_path);
    }
    require_extension(g.make.output, ".vdb", "grid writes .vdb files");
    check_files({*g.from_mesh ? std::vector<std::string>{g.surface} : std::vector<std::string>{}, {g.make.output}},
                context.report_path);
    if (*g.sphere) {
        default_voxel(g, g.sphere, g.radius, 120);
        return run_grid_sphere(g.make, g.center, g.radius);
    }
    if (*g.box) {
        default_voxel(g, g.box, std::min({g.max[0] - g.min[0], g.max[1] - g.min[1], g.max[2] - g.min[2]}), 240);
        return run_grid_box(g.make, g.min, g.max);
    }
    if (*g.platonic) {
        default_voxel(g, g.platonic, g.scale, 120);
        return run_grid_platonic(g.make, g.faces, g.scale, g.center);
    }
    g.make.voxel_given = g.from_mesh->count("--voxel") > 0;
    return run_grid_from_mesh(g.make, g.surface, g.allow_open);
}

}  // namespace

Subcommand add_grid(CLI::App& app, Context& context) {
    CLI::App* grid = app.add_subcommand("grid", "Make OpenVDB level sets, describe .vdb files");
    grid->require_subcommand(1);
    auto g = std::make_shared<GridCommand>();
    add_subcommands(grid, *g);
    return {grid, [g, &context] { return run(*g, context); }};
}

}  // namespace tetstream::cli
