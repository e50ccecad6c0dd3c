// tetstream — laying out a scalar grid in bricks; see bricked_grid.h.
#include "tetstream/criteria/bricked_grid.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstring>
#include <map>

namespace tetstream {
namespace {

/// The largest dense region table laid out (4 bytes an entry): 2^24 regions
/// span a box of 2^45 voxels. A sparser grid is sampled through its accessor.
constexpr std::size_t kMaxRegionTable = std::size_t(1) << 24;

std::uint64_t bits_of(double v) {
    std::uint64_t b;
    std::memcpy(&b, &v, sizeof b);
    return b;
}

bool is_float(double v) {
    return bits_of(static_cast<double>(static_cast<float>(v))) == bits_of(v);
}

}  // namespace

bool holds_only_floats(const openvdb::DoubleGrid& grid) {
    if (!is_float(grid.background())) return false;
    for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
        const double* v = leaf->buffer().data();
        for (openvdb::Index i = 0; i < leaf->size(); ++i)
            if (!is_float(v[i])) return false;
    }
    for (auto it = grid.tree().cbeginValueAll(); it; ++it)
        if (!it.isVoxelValue() && !is_float(*it)) return false;
    return true;
}

BrickedGrid::BrickedGrid(const openvdb::DoubleGrid& grid) {
    using Leaf = openvdb::DoubleTree::LeafNodeType;
    const openvdb::DoubleTree& tree = grid.tree();
    // Blocks (8^3 voxels, a leaf node's) by their coordinates: voxel >> 3.
    std::vector<openvdb::Coord> leaf_blocks;
    leaf_blocks.reserve(tree.leafCount());
    for (auto leaf = tree.cbeginLeaf(); leaf; ++leaf) {
        const openvdb::Coord o = leaf->origin();
        leaf_blocks.emplace_back(o.x() >> 3, o.y() >> 3, o.z() >> 3);
    }
    if (leaf_blocks.empty()) return;  // tiles only: the accessor is as fast
    // A stencil based in block b reads blocks b .. b + 1, so the blocks that
    // can see a leaf node are those of the leaf nodes and their low sides.
    openvdb::Coord lo = leaf_blocks[0], hi = leaf_blocks[0];
    for (const openvdb::Coord& b : leaf_blocks) {
        lo.minComponent(b);
        hi.maxComponent(b);
    }
    lo -= openvdb::Coord(1, 1, 1);
    constexpr int kBlockLog2 = kRegionLog2 - 3;
    region_origin_ = openvdb::Coord(lo.x() >> kBlockLog2, lo.y() >> kBlockLog2, lo.z() >> kBlockLog2);
    std::size_t table = 1;
    for (int a = 0; a < 3; ++a) {
        region_dims_[a] = static_cast<std::uint32_t>((hi[a] >> kBlockLog2) - region_origin_[a] + 1);
        table *= region_dims_[a];
    }
    if (table > kMaxRegionTable) {
        region_dims_[0] = region_dims_[1] = region_dims_[2] = 0;
        return;
    }
    auto region_slot = [&](const openvdb::Coord& block) {
        const std::size_t x = std::size_t((block.x() >> kBlockLog2) - region_origin_.x());
        const std::size_t y = std::size_t((block.y() >> kBlockLog2) - region_origin_.y());
        const std::size_t z = std::size_t((block.z() >> kBlockLog2) - region_origin_.z());
        return (x * region_dims_[1] + y) * region_dims_[2] + z;
    };
    regions_.assign(table, -1);
    for (const openvdb::Coord& b : leaf_blocks)
        for (int d = 0; d < 8; ++d)
            regions_[region_slot(b.offsetBy(-(d >> 2 & 1), -(d >> 1 & 1), -(d & 1)))] = 0;
    std::vector<openvdb::Coord> region_block_origin;  // per region, its first block
    for (std::size_t x = 0; x < region_dims_[0]; ++x)
        for (std::size_t y = 0; y < region_dims_[1]; ++y)
            for (std::size_t z = 0; z < region_dims_[2]; ++z) {
                std::int32_t& r = regions_[(x * region_dims_[1] + y) * region_dims_[2] + z];
                if (r < 0) continue;
                r = static_cast<std::int32_t>(region_block_origin.size());
                region_block_origin.emplace_back((region_origin_.x() + int(x)) * kRegionBlocks,
                                                 (region_origin_.y() + int(y)) * kRegionBlocks,
                                                 (region_origin_.z() + int(z)) * kRegionBlocks);
            }
    region_count_ = region_block_origin.size();

    // Each block: a brick (marked 0 for now) if its stencils can see two
    // values, else the one value its eight blocks hold (tiles or background).
    blocks_.assign(region_count_ * kBlocksPerRegion, 0);
    std::vector<double> one_value(region_count_ * kBlocksPerRegion, 0.0);
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, region_count_), [&](const tbb::blocked_range<std::size_t>& rs) {
            auto accessor = grid.getConstAccessor();
            for (std::size_t r = rs.begin(); r != rs.end(); ++r)
                for (int n = 0; n < kBlocksPerRegion; ++n) {
                    const openvdb::Coord block = region_block_origin[r].offsetBy(n >> 8, (n >> 4) & (kRegionBlocks - 1),
                                                                                 n & (kRegionBlocks - 1));
                    bool brick = false;
                    double first = 0.0;
                    for (int d = 0; d < 8 && !brick; ++d) {
                        const openvdb::Coord voxel((block.x() + (d >> 2 & 1)) * 8, (block.y() + (d >> 1 & 1)) * 8,
                                                   (block.z() + (d & 1)) * 8);
                        if (accessor.probeConstLeaf(voxel)) {
                            brick = true;
                            break;
                        }
                        const double v = accessor.getValue(voxel);
                        if (d == 0)
                            first = v;
                        else if (bits_of(v) != bits_of(first))
                            brick = true;
                    }
                    const std::size_t at = r * kBlocksPerRegion + std::size_t(n);
                    blocks_[at] = brick ? 0 : -1;
                    one_value[at] = first;
                }
        });
    // Number the bricks and the distinct values, in table order.
    std::map<std::uint64_t, std::int32_t> constant_index;
    std::vector<openvdb::Coord> brick_block;
    for (std::size_t r = 0; r < region_count_; ++r)
        for (int n = 0; n < kBlocksPerRegion; ++n) {
            std::int32_t& e = blocks_[r * kBlocksPerRegion + std::size_t(n)];
            if (e == 0) {
                e = static_cast<std::int32_t>(brick_block.size());
                brick_block.push_back(
                    region_block_origin[r].offsetBy(n >> 8, (n >> 4) & (kRegionBlocks - 1), n & (kRegionBlocks - 1)));
            } else {
                const double v = one_value[r * kBlocksPerRegion + std::size_t(n)];
                auto [it, added] = constant_index.try_emplace(bits_of(v), static_cast<std::int32_t>(constants_.size()));
                if (added) constants_.push_back(v);
                e = ~it->second;
            }
        }
    brick_count_ = brick_block.size();
    std::vector<double>().swap(one_value);

    // Fill the bricks: the block's own 8^3 voxels from its leaf node's buffer
    // (or its tile), the +1 faces through the accessor.
    single_ = holds_only_floats(grid);
    if (single_)
        floats_.resize(brick_count_ * kBrickValues);
    else
        doubles_.resize(brick_count_ * kBrickValues);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, brick_count_), [&](const tbb::blocked_range<std::size_t>& bs) {
        auto accessor = grid.getConstAccessor();
        for (std::size_t b = bs.begin(); b != bs.end(); ++b) {
            const openvdb::Coord o(brick_block[b].x() * 8, brick_block[b].y() * 8, brick_block[b].z() * 8);
            const Leaf* leaf = accessor.probeConstLeaf(o);
            const double tile = leaf ? 0.0 : accessor.getValue(o);
            auto put = [&](int i, int j, int k, double v) {
                const std::size_t at = b * kBrickValues + std::size_t(i * 81 + j * 9 + k);
                if (single_)
                    floats_[at] = static_cast<float>(v);
                else
                    doubles_[at] = v;
            };
            for (int i = 0; i < 9; ++i)
                for (int j = 0; j < 9; ++j)
                    for (int k = 0; k < 9; ++k) {
                        if (i < 8 && j < 8 && k < 8)
                            put(i, j, k, leaf ? leaf->buffer()[Leaf::coordToOffset(o.offsetBy(i, j, k))] : tile);
                        else
                            put(i, j, k, accessor.getValue(o.offsetBy(i, j, k)));
                    }
        }
    });
}

std::size_t BrickedGrid::memory_bytes() const {
    return regions_.size() * sizeof(std::int32_t) + blocks_.size() * sizeof(std::int32_t) +
           constants_.size() * sizeof(double) + floats_.size() * sizeof(float) + doubles_.size() * sizeof(double);
}

}  // namespace tetstream
