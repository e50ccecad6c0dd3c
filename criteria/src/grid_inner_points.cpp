// tetstream — the leaf value bounds of Fig. 4's grid tests
// (grid_inner_points.h).
#include "tetstream/criteria/grid_inner_points.h"

#include <cmath>
#include <limits>

namespace tetstream {

std::uint64_t LeafValueBounds::node_key(const openvdb::Coord& origin) {
    // Leaf origins are multiples of 8: 21 bits an axis after the shift
    // cover index coordinates of +-2^23, beyond any grid OpenVDB writes.
    const auto axis = [](int c) { return std::uint64_t(std::uint32_t(c >> 3) & 0x1FFFFFu); };
    return axis(origin.x()) | axis(origin.y()) << 21 | axis(origin.z()) << 42;
}

LeafValueBounds::LeafValueBounds(const openvdb::DoubleGrid& grid) : grid_(&grid) {
    for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
        double least = leaf->getFirstValue(), most = least;
        for (auto v = leaf->cbeginValueAll(); v; ++v) {
            least = std::min(least, *v);
            most = std::max(most, *v);
        }
        nodes_.emplace(node_key(leaf->origin()), std::make_pair(least, most));
    }
}

bool LeafValueBounds::may_reach(const Vec3& lo, const Vec3& hi, double iso, bool above,
                                const openvdb::DoubleGrid::ConstAccessor& accessor) const {
    // The box in index space, from its eight corners (any affine transform),
    // widened to the voxels a trilinear sample inside it reads.
    openvdb::Vec3d least(std::numeric_limits<double>::max()), most(-std::numeric_limits<double>::max());
    for (int c = 0; c < 8; ++c) {
        const openvdb::Vec3d x = grid_->transform().worldToIndex(
            openvdb::Vec3d(c & 1 ? hi[0] : lo[0], c & 2 ? hi[1] : lo[1], c & 4 ? hi[2] : lo[2]));
        least = openvdb::math::minComponent(least, x);
        most = openvdb::math::maxComponent(most, x);
    }
    if (!std::isfinite(least.x() + least.y() + least.z() + most.x() + most.y() + most.z())) return true;
    const openvdb::Coord from(int(std::floor(least.x())) & ~7, int(std::floor(least.y())) & ~7,
                              int(std::floor(least.z())) & ~7);
    const openvdb::Coord to(int(std::floor(most.x())) + 1, int(std::floor(most.y())) + 1,
                            int(std::floor(most.z())) + 1);
    const auto past = [&](double least_value, double most_value) {
        return above ? most_value >= iso : least_value < iso;
    };
    for (int x = from.x(); x <= to.x(); x += 8)
        for (int y = from.y(); y <= to.y(); y += 8)
            for (int z = from.z(); z <= to.z(); z += 8) {
                const openvdb::Coord origin(x, y, z);
                const auto node = nodes_.find(node_key(origin));
                if (node != nodes_.end()) {
                    if (past(node->second.first, node->second.second)) return true;
                } else {
                    // No leaf node: the region holds one value, a tile's or
                    // the background.
                    const double value = accessor.getValue(origin);
                    if (past(value, value)) return true;
                }
            }
    return false;
}

}  // namespace tetstream
