// tetstream grid: level sets from OpenVDB's tools, and .vdb descriptions.
#pragma once

#include <array>
#include <string>

namespace tetstream::cli {

struct GridMakeOptions {
    double voxel = 0.0025;
    bool voxel_given = true;  ///< false: from-mesh picks 1/400 of the surface's largest extent
    double half_width = 3.0;  ///< narrow band half-width, in voxels
    std::string name = "surface";
    std::string output;
};

int run_grid_sphere(const GridMakeOptions& o, const std::array<double, 3>& center, double radius);
int run_grid_box(const GridMakeOptions& o, const std::array<double, 3>& lo, const std::array<double, 3>& hi);
int run_grid_platonic(const GridMakeOptions& o, int faces, double scale, const std::array<double, 3>& center);
/// STL (ASCII or binary), OBJ, PLY (ASCII or binary little-endian) to a
/// level set; a surface that is not closed is refused unless `allow_open`.
int run_grid_from_mesh(const GridMakeOptions& o, const std::string& surface, bool allow_open);
int run_grid_info(const std::string& path);

}  // namespace tetstream::cli
