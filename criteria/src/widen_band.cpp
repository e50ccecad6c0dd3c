// tetstream — widening a level set's narrow band by fast sweeping
// (GridSet::widen_band, grid_set.h). Its own file: OpenVDB's FastSweeping
// is the heaviest template code the library compiles.
#include "tetstream/criteria/bricked_grid.h"
#include "tetstream/criteria/grid_set.h"

#include "grid_conversion.h"

#include <openvdb/tools/FastSweeping.h>

#include <cmath>
#include <limits>

namespace tetstream {

using detail::converted;
using detail::finish_scalar;
using detail::to_double;

bool GridSet::widen_band(std::size_t index, double distance) {
    Field& f = fields_.at(index);
    if (!f.level_set) return false;
    const double background = f.scalar->background();
    if (background >= distance) return false;
    // Fast sweeping (tools::dilateSdf) extends the signed distance outwards
    // from the band it has, keeping the values inside; it is deterministic,
    // so every run and every shard samples the same grid.
    const int voxels = static_cast<int>(std::ceil((distance - background) / f.voxel)) + 1;
    // Dilation over all 26 neighbours: N steps reach N voxels in every
    // direction (over faces only, N / sqrt(3) along a diagonal, where the
    // band would end short of `distance` and jump to the background).
    // A float grid (held as double) is widened in float, so that its values
    // stay floats and its bricks half the size (bricked_grid.h).
    constexpr auto nn = openvdb::tools::NN_FACE_EDGE_VERTEX;
    const bool floats = holds_only_floats(*f.scalar);
    openvdb::DoubleGrid::Ptr wide =
        floats ? to_double(*openvdb::tools::dilateSdf(*converted<openvdb::FloatGrid>(*f.scalar), voxels, nn))
               : openvdb::tools::dilateSdf(*f.scalar, voxels, nn);
    // Every value clamped to +-limit, the least (float) value >= distance,
    // which becomes the background. The band holds true distances out to at
    // least `distance`, so only values beyond it change, and no test of an
    // edge (half of it shorter than `distance`) can tell them apart; but
    // unclamped, the outermost voxels of the band (true distances short of
    // the background the sweep sets) would meet the background with a jump
    // of several voxels' worth, and the grid's gradient bound
    // (BrickedGrid::gradient_bound), which lets the surface test skip
    // samples, would be that jump.
    double limit = distance;
    if (floats) {
        float l = static_cast<float>(distance);
        if (static_cast<double>(l) < distance) l = std::nextafter(l, std::numeric_limits<float>::infinity());
        limit = l;
    }
    auto clamp = [limit](double v) { return v > limit ? limit : v < -limit ? -limit : v; };
    for (auto leaf = wide->tree().beginLeaf(); leaf; ++leaf)
        for (openvdb::Index i = 0; i < leaf->size(); ++i)
            leaf->setValueOnly(i, clamp(leaf->getValue(i)));
    auto tile = wide->tree().beginValueAll();
    tile.setMaxDepth(openvdb::DoubleTree::ValueAllIter::LEAF_DEPTH - 1);  // tiles only
    for (; tile; ++tile)
        tile.setValue(clamp(*tile));
    wide->tree().root().setBackground(limit, false);
    wide->setName(f.name);
    wide->setGridClass(openvdb::GRID_LEVEL_SET);
    f.scalar = wide;
    finish_scalar(f);
    if (f.scalar->background() < distance)
        throw GridError(f.label() + ": could not widen the narrow band to " + std::to_string(distance));
    return true;
}

}  // namespace tetstream
